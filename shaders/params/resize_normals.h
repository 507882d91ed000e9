#include "params_prelude.h"
OFFNET_PARAMS_BEGIN
// Float32 [C, H, W] -> cv::resize(INTER_LINEAR) on float32 (OpenCV's float path, reproduced:
// host-computed float weights, horizontal then vertical pass, no FMA). reference/ops resize_normals.
struct ResizeNormalsParams {
    uint channels;
    uint in_w;
    uint in_h;
    uint out_w;
    uint out_h;
    uint pad0;
    uint pad1;
    uint pad2;
};
OFFNET_PARAMS_END
