// Folding a single-head attention block's q and proj linears into its kv linear (used by the
// device network, model/offnet/gpu_network.cpp, and checked layer by layer by offnet validate).
//   q.k * scale = t.(scale Wq^T k) + scale bq.k   and   Wp (sum_m p_m v_m) + bp = sum_m p_m (Wp v_m) + bp
// (softmax weights sum to 1). So one linear on the reduced tokens r gives, per key,
//   K' = scale Wq^T (Wk r + bk),  V' = Wp (Wv r + bv),  b = scale bq.(Wk r + bk)
// as a [M, 2C + 4] row (b in column 2C), and the attention, fed the normed tokens t as queries,
// adds bp and the residual (gpu::attention with gpu::AttentionFolded): no q and no proj linear
// over the N tokens. With several heads K' and V' would be C wide per head, so those blocks stay
// literal.
#pragma once
#include <string>
#include <utility>

#include "offnet/network.hpp"

namespace offnet {

// Blocks of this stage fold: one head, a spatial reduction, and C = 64 (the attention_d64 shader).
bool attention_foldable(const NetConfig& cfg, int stage);

// The folded kv weight of block `prefix` ("block1.0.") in nn.Linear layout [2C + 4, C] and its
// bias [2C + 4], computed in double.
std::pair<Tensor, Tensor> fold_attention(const StateDict& st, const std::string& prefix, int c);

}  // namespace offnet
