#include "offnet/error.hpp"
#include "reference/ops/ref_ops.hpp"

namespace offnet::ref {

Tensor chw_to_tokens(const Tensor& x) {
    require(x.rank() >= 3, "chw_to_tokens: input must be [..., C, H, W]");
    const int64_t c = x.dim(-3), hw = x.dim(-2) * x.dim(-1);
    Tensor t({hw, c});
    for (int64_t ch = 0; ch < c; ++ch)
        for (int64_t p = 0; p < hw; ++p) t.data[p * c + ch] = x.data[ch * hw + p];
    return t;
}

Tensor tokens_to_chw(const Tensor& tokens, int h, int w) {
    require(tokens.rank() == 2 && tokens.shape[0] == int64_t(h) * w, "tokens_to_chw: token count is not h*w");
    const int64_t c = tokens.shape[1], hw = int64_t(h) * w;
    Tensor x({1, c, h, w});
    for (int64_t ch = 0; ch < c; ++ch)
        for (int64_t p = 0; p < hw; ++p) x.data[ch * hw + p] = tokens.data[p * c + ch];
    return x;
}

std::pair<Tensor, Tensor> split_kv(const Tensor& kv) {
    require(kv.rank() == 2 && kv.shape[1] % 2 == 0, "split_kv: input must be [M, 2C], got " + kv.shape_str());
    const int64_t m = kv.shape[0], c = kv.shape[1] / 2;
    Tensor k({m, c}), v({m, c});
    for (int64_t r = 0; r < m; ++r)
        for (int64_t j = 0; j < c; ++j) {
            k.data[r * c + j] = kv.data[r * 2 * c + j];
            v.data[r * c + j] = kv.data[r * 2 * c + c + j];
        }
    return {std::move(k), std::move(v)};
}

Tensor transpose2d(const Tensor& x) {
    require(x.rank() == 2, "transpose2d: input must be 2-D, got " + x.shape_str());
    const int64_t r = x.shape[0], c = x.shape[1];
    Tensor t({c, r});
    for (int64_t i = 0; i < r; ++i)
        for (int64_t j = 0; j < c; ++j) t.data[j * r + i] = x.data[i * c + j];
    return t;
}

}  // namespace offnet::ref
