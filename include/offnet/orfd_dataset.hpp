// Walks an ORFD dataset folder (spec section 5):
//   ROOT/{training,validation,testing}/<sequence>/{image_data,dense_depth,sparse_depth,
//        lidar_data,calib,gt_image}/
// A frame is named by its timestamp: image_data/<ts>.png, dense_depth/<ts>.png,
// sparse_depth/<ts>.png, lidar_data/<ts>.bin, calib/<ts>.txt, gt_image/<ts>_fillcolor.png.
// PATH may also be one sequence folder (it has at least one of those sub-folders).
#pragma once
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "offnet/export.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

// The parts of a frame; which of them a caller needs depends on the job (infer from dense depth
// needs no lidar or gt; eval needs gt).
enum OrfdPart : unsigned {
    kOrfdImage = 1u << 0,
    kOrfdDenseDepth = 1u << 1,
    kOrfdSparseDepth = 1u << 2,
    kOrfdLidar = 1u << 3,
    kOrfdCalib = 1u << 4,
    kOrfdGt = 1u << 5,
};
// What evaluation from dense depth needs: image, dense depth, calib, gt.
constexpr unsigned kOrfdEvalParts = kOrfdImage | kOrfdDenseDepth | kOrfdCalib | kOrfdGt;
// What inference from dense depth needs.
constexpr unsigned kOrfdInferParts = kOrfdImage | kOrfdDenseDepth | kOrfdCalib;

struct OrfdFrame {
    std::string split;      // "training" / "validation" / "testing"; "" for a sequence folder
    std::string sequence;   // the sequence folder's name
    std::string timestamp;  // e.g. "1623721491895"
    std::string image, dense_depth, sparse_depth, lidar, calib, gt;  // full paths (may not exist)
    std::vector<std::string> missing;                                // paths of the required parts that do not exist
    bool complete() const { return missing.empty(); }
};

// Lists the frames of `split` under ROOT (or of the sequence folder PATH; split is then ignored),
// sequences in name order and frames in timestamp order (numeric where both names are digits).
// A frame is any timestamp that names a file in one of the six sub-folders, so a frame missing
// its image is still listed and reported. `required` (OrfdPart bits) says which parts are
// checked for existence into OrfdFrame::missing.
// Errors (offnet::Error naming the path): PATH missing; neither a root (no PATH/<split>/) nor a
// sequence folder; a split name other than the three; a split with no sequence or no frame.
std::vector<OrfdFrame> list_orfd_frames(const std::string& path, const std::string& split,
                                        unsigned required = kOrfdEvalParts);

// The frame that a path to one of its files names: <sequence folder>/<part folder>/<ts><suffix>,
// e.g. ROOT/testing/seq1/image_data/1623721491895.png or .../gt_image/<ts>_fillcolor.png (the
// lines of `--frames LIST`). The split is the name of the sequence folder's parent when that is
// training, validation or testing, else "". Errors (naming the path): the file's folder is not one
// of the six part folders, or its name does not end as that folder's files do.
OrfdFrame orfd_frame_of_file(const std::string& path, unsigned required = kOrfdEvalParts);

// A deterministic part of a frame list, the same on every machine: shard `index` (0-based) of
// `count` is the contiguous block [floor(index T / count), floor((index + 1) T / count)) of the T
// frames in list order. Blocks are balanced by count (their sizes differ by at most one), cover
// every frame exactly once, and keep a sequence's frames together (sequence pipelining and
// cache locality). A shard may be empty when count > T.
struct FrameShard {
    int index = 0;
    int count = 1;
};
// "I/N" with 0 <= I < N <= 1000000; InvalidArgument naming the text and that form otherwise.
FrameShard parse_frame_shard(const std::string& text);
// [begin, end) of shard `shard` of `total` frames. InvalidArgument for an index out of range.
std::pair<size_t, size_t> shard_range(size_t total, const FrameShard& shard);

// The frames with a missing part.
std::vector<OrfdFrame> incomplete_frames(const std::vector<OrfdFrame>& frames);

// --strict: throws an offnet::Error listing the incomplete frames' missing paths (the first few
// and a count) when any frame is incomplete.
void require_complete(const std::vector<OrfdFrame>& frames);

}  // namespace offnet
OFFNET_PUBLIC_END
