// The check that a calibration's rotation is one, shared by every calibration reader (ORFD and
// KITTI calib files, camera_info YAML): a scaled or sheared matrix such as 1000 I would project
// every LiDAR point wrongly without any other sign.
#pragma once
#include <cstddef>
#include <string>

namespace offnet {

// Refuses (offnet::Error) a 3x3 that is not a rotation: R^T R = I to 1e-3 (what six printed
// decimals keep) and det +1 (not a mirror). Element (i, j) is m[i * stride + j]; `what` names the
// matrix in the message, e.g. "calib file X: cam_RT's rotation (its upper-left 3x3)".
void require_rotation(const double* m, size_t stride, const std::string& what);

}  // namespace offnet
