// model/offnet/attention_fold.hpp: the algebra.
#include "model/offnet/attention_fold.hpp"

#include <cmath>

namespace offnet {

bool attention_foldable(const NetConfig& cfg, int stage) {
    const int i = stage - 1;
    return cfg.heads[i] == 1 && cfg.sr_ratios[i] > 1 && cfg.dims[i] == 64;
}

std::pair<Tensor, Tensor> fold_attention(const StateDict& st, const std::string& prefix, int c) {
    auto get = [&](const std::string& n) -> const Tensor& { return st.tensors.at(prefix + n); };
    const Tensor &wq = get("attn.q.weight"), &bq = get("attn.q.bias");
    const Tensor &wkv = get("attn.kv.weight"), &bkv = get("attn.kv.bias");  // rows [0,C) K, [C,2C) V
    const Tensor& wp = get("attn.proj.weight");  // its bias is added by the attention's epilogue
    const double scale = 1.0 / std::sqrt(double(c));
    auto at = [](const Tensor& w, int r, int k, int cols) { return double(w.data[int64_t(r) * cols + k]); };
    Tensor w({2 * c + 4, c}), b({2 * c + 4});
    for (int n = 0; n < c; ++n) {
        for (int k = 0; k < c; ++k) {
            double kq = 0, vp = 0;
            for (int o = 0; o < c; ++o) {
                kq += at(wq, o, n, c) * at(wkv, o, k, c);
                vp += at(wp, n, o, c) * at(wkv, c + o, k, c);
            }
            w.data[int64_t(n) * c + k] = static_cast<float>(scale * kq);
            w.data[int64_t(c + n) * c + k] = static_cast<float>(vp);
        }
        double kb = 0, vb = 0;
        for (int o = 0; o < c; ++o) {
            kb += at(wq, o, n, c) * bkv.data[o];
            vb += at(wp, n, o, c) * bkv.data[c + o];
        }
        b.data[n] = static_cast<float>(scale * kb);
        b.data[c + n] = static_cast<float>(vb);
    }
    double bb = 0;
    for (int k = 0; k < c; ++k) {
        double acc = 0;
        for (int o = 0; o < c; ++o) acc += at(wkv, o, k, c) * bq.data[o];
        w.data[int64_t(2 * c) * c + k] = static_cast<float>(scale * acc);
    }
    for (int o = 0; o < c; ++o) bb += double(bq.data[o]) * bkv.data[o];
    b.data[2 * c] = static_cast<float>(scale * bb);
    return {w, b};
}

}  // namespace offnet
