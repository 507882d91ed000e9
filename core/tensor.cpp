#include "offnet/tensor.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "offnet/error.hpp"
#include "offnet/file_io.hpp"

namespace offnet {

// 4 TiB of float32: beyond any real tensor, and far from int64 overflow in byte counts.
constexpr int64_t kMaxTensorElements = int64_t(1) << 40;

int64_t shape_numel(const std::vector<int64_t>& shape) {
    int64_t n = 1;
    for (int64_t d : shape) {
        require(d >= 0, "tensor shape has a negative dimension: " + shape_to_string(shape));
        require(!__builtin_mul_overflow(n, d, &n) && n <= kMaxTensorElements,
                "tensor shape " + shape_to_string(shape) + " has more than 2^40 elements");
    }
    return n;
}

void require_finite(const Tensor& t, const std::string& what) {
    const float* p = t.ptr();
    const size_t n = t.data.size();
    size_t i = 0;
    while (i < n && std::isfinite(p[i])) ++i;
    if (i == n) return;
    std::string index;
    size_t rest = i;
    std::vector<int64_t> idx(t.shape.size());
    for (size_t d = t.shape.size(); d-- > 0;) {
        const size_t extent = static_cast<size_t>(t.shape[d]);
        idx[d] = static_cast<int64_t>(extent ? rest % extent : 0);
        rest = extent ? rest / extent : 0;
    }
    for (size_t d = 0; d < idx.size(); ++d) index += (d ? ", " : "") + std::to_string(idx[d]);
    throw Error(what + " has " + (std::isnan(p[i]) ? "NaN" : "inf") + " at index [" + index + "] (flat " +
                std::to_string(i) + " of " + std::to_string(n) + "); only finite values are accepted");
}

std::string shape_to_string(const std::vector<int64_t>& shape) {
    std::ostringstream s;
    for (size_t i = 0; i < shape.size(); ++i) s << (i ? "x" : "") << shape[i];
    if (shape.empty()) s << "scalar";
    return s.str();
}

Tensor::Tensor(std::vector<int64_t> shape_, float fill)
    : shape(std::move(shape_)), data(static_cast<size_t>(shape_numel(shape)), fill) {}

Tensor::Tensor(std::vector<int64_t> shape_, std::vector<float> data_)
    : shape(std::move(shape_)), data(std::move(data_)) {
    require(shape_numel(shape) == numel(), "tensor data has " + std::to_string(data.size()) + " elements but shape " +
                                               shape_to_string(shape) + " needs " + std::to_string(shape_numel(shape)));
}

int64_t Tensor::dim(int i) const {
    int r = rank();
    int j = i < 0 ? r + i : i;
    require(j >= 0 && j < r, "tensor of shape " + shape_str() + " has no dimension " + std::to_string(i));
    return shape[static_cast<size_t>(j)];
}

Tensor Tensor::reshaped(std::vector<int64_t> new_shape) const {
    int64_t known = 1;
    int unknown = -1;
    for (size_t i = 0; i < new_shape.size(); ++i) {
        if (new_shape[i] == -1) {
            require(unknown < 0, "reshape: more than one -1 in " + shape_to_string(new_shape));
            unknown = static_cast<int>(i);
        } else {
            known *= new_shape[i];
        }
    }
    if (unknown >= 0 && known > 0) new_shape[static_cast<size_t>(unknown)] = numel() / known;
    require(shape_numel(new_shape) == numel(), "cannot reshape " + shape_str() + " to " + shape_to_string(new_shape));
    return Tensor(new_shape, data);
}

std::string Tensor::shape_str() const { return shape_to_string(shape); }

// ---- .npy -------------------------------------------------------------------------------------
// Format (numpy/lib/format.py): "\x93NUMPY", major (1, 2 or 3), minor 0, header length (u16 for
// v1, u32 for v2/3), then a Python dict literal {'descr': '<f4', 'fortran_order': False,
// 'shape': (a, b), } padded with spaces and ended by '\n' so that the data starts at a multiple of
// 64 bytes (16 in files from numpy < 1.14), then exactly prod(shape) * 4 data bytes. Read
// strictly: a header that is shorter, longer or differently padded than that would shift the data.

namespace {

// A strict reader of the header's dict literal: three keys, each once, values of exactly the
// forms numpy writes.
class NpyHeader {
public:
    NpyHeader(const std::string& text, const std::string& path) : s_(text), path_(path) {}

    void parse(std::string& descr, bool& fortran, std::vector<int64_t>& shape) {
        bool seen_descr = false, seen_fortran = false, seen_shape = false;
        expect('{');
        while (true) {
            skip_space();
            if (peek() == '}') break;
            const std::string key = quoted("key");
            skip_space();
            expect(':');
            skip_space();
            if (key == "descr") {
                once(seen_descr, key);
                descr = quoted("'descr' value");
            } else if (key == "fortran_order") {
                once(seen_fortran, key);
                fortran = boolean();
            } else if (key == "shape") {
                once(seen_shape, key);
                shape = tuple();
            } else {
                fail("unknown key '" + key + "'");
            }
            skip_space();
            if (peek() == ',') {
                ++pos_;
                continue;
            }
            skip_space();
            if (peek() != '}') fail("expected ',' or '}' after the '" + key + "' entry");
        }
        ++pos_;
        if (!seen_descr) fail("no 'descr' entry");
        if (!seen_fortran) fail("no 'fortran_order' entry");
        if (!seen_shape) fail("no 'shape' entry");
        // After the dict: spaces (the padding), then the one '\n' that ends the header.
        while (pos_ < s_.size() && s_[pos_] == ' ') ++pos_;
        if (pos_ + 1 != s_.size() || s_[pos_] != '\n')
            fail("the header must end with spaces and one newline after the dict (a header length "
                 "that does not match the header shifts the data)");
    }

private:
    [[noreturn]] void fail(const std::string& what) const {
        throw Error(path_ + ": malformed .npy header at byte " + std::to_string(pos_) + ": " + what);
    }
    char peek() const { return pos_ < s_.size() ? s_[pos_] : '\0'; }
    void skip_space() {
        while (pos_ < s_.size() && s_[pos_] == ' ') ++pos_;
    }
    void expect(char c) {
        if (peek() != c) fail(std::string("expected '") + c + "'");
        ++pos_;
    }
    void once(bool& seen, const std::string& key) {
        if (seen) fail("'" + key + "' appears twice");
        seen = true;
    }
    std::string quoted(const char* what) {
        const char q = peek();
        if (q != '\'' && q != '"') fail(std::string("expected a quoted ") + what);
        const size_t end = s_.find(q, pos_ + 1);
        if (end == std::string::npos) fail(std::string("unterminated ") + what);
        std::string v = s_.substr(pos_ + 1, end - pos_ - 1);
        pos_ = end + 1;
        return v;
    }
    bool boolean() {
        for (const char* word : {"False", "True"}) {
            const size_t n = std::strlen(word);
            if (s_.compare(pos_, n, word) == 0) {
                pos_ += n;
                return word[0] == 'T';
            }
        }
        fail("'fortran_order' must be True or False");
    }
    // (a, b, c) or (a,) or (): non-negative decimal integers only.
    std::vector<int64_t> tuple() {
        expect('(');
        std::vector<int64_t> dims;
        int64_t numel = 1;
        while (true) {
            skip_space();
            if (peek() == ')') break;
            const size_t start = pos_;
            int64_t d = 0;
            while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') {
                if (__builtin_mul_overflow(d, int64_t(10), &d) || __builtin_add_overflow(d, s_[pos_] - '0', &d))
                    fail("shape dimension too large");
                ++pos_;
            }
            if (pos_ == start) fail("a shape dimension is not a non-negative integer");
            if (__builtin_mul_overflow(numel, d, &numel) || numel > kMaxNpyElements)
                fail("shape has more than " + std::to_string(kMaxNpyElements) + " elements");
            dims.push_back(d);
            skip_space();
            if (peek() == ',') {
                ++pos_;
                continue;
            }
            skip_space();
            if (peek() != ')') fail("expected ',' or ')' in the shape");
        }
        ++pos_;
        return dims;
    }

    static constexpr int64_t kMaxNpyElements = int64_t(1) << 40;
    const std::string& s_;
    const std::string& path_;
    size_t pos_ = 0;
};

}  // namespace

Tensor load_npy(const std::string& path) {
    require_input_file(path, ".npy file");
    std::ifstream f(path, std::ios::binary | std::ios::ate);
    require(f.good(), path + ": cannot open .npy file");
    const std::streamoff file_size = f.tellg();
    require(file_size >= 0, path + ": cannot determine the .npy file's size");
    f.seekg(0);
    unsigned char magic[8];
    f.read(reinterpret_cast<char*>(magic), 8);
    require(f.gcount() == 8 && std::memcmp(magic, "\x93NUMPY", 6) == 0, path + ": not a .npy file (bad magic)");
    const int major = magic[6], minor = magic[7];
    require(major >= 1 && major <= 3 && minor == 0, path + ": .npy format version " + std::to_string(major) + "." +
                                                        std::to_string(minor) +
                                                        " is not supported (expected 1.0, 2.0 or 3.0)");
    const int len_bytes = major == 1 ? 2 : 4;
    unsigned char b[4] = {0, 0, 0, 0};
    f.read(reinterpret_cast<char*>(b), len_bytes);
    require(f.gcount() == len_bytes, path + ": truncated .npy header");
    const uint64_t header_len = b[0] | (b[1] << 8) | (b[2] << 16) | (static_cast<uint64_t>(b[3]) << 24);
    const uint64_t data_start = 8 + len_bytes + header_len;
    require(data_start <= static_cast<uint64_t>(file_size),
            path + ": .npy header length " + std::to_string(header_len) + " runs past the end of the " +
                std::to_string(file_size) + "-byte file (truncated?)");
    // The format asks writers to pad the header to 64 bytes, but numpy.load reads any length, so
    // a header that is not aligned is read too (the data size check below still holds).
    std::string header(static_cast<size_t>(header_len), '\0');
    f.read(header.data(), static_cast<std::streamsize>(header_len));
    require(static_cast<uint64_t>(f.gcount()) == header_len, path + ": truncated .npy header");

    std::string descr;
    bool fortran = false;
    std::vector<int64_t> shape;
    NpyHeader(header, path).parse(descr, fortran, shape);
    require(descr == "<f4", path + ": .npy dtype is '" + descr + "', expected '<f4' (float32 little-endian)");
    require(!fortran, path + ": .npy is Fortran-ordered, expected C order");
    const uint64_t data_bytes = static_cast<uint64_t>(shape_numel(shape)) * 4;
    const uint64_t have = static_cast<uint64_t>(file_size) - data_start;
    // Compare with the file size before allocating: a small file cannot claim a huge array.
    require(have == data_bytes, path + ": .npy data is " + std::to_string(have) + " bytes, but float32 of shape " +
                                    shape_to_string(shape) + " needs exactly " + std::to_string(data_bytes) +
                                    (have < data_bytes ? " (truncated?)" : " (trailing bytes?)"));
    Tensor t(shape);
    f.read(reinterpret_cast<char*>(t.ptr()), static_cast<std::streamsize>(t.bytes()));
    require(static_cast<size_t>(f.gcount()) == t.bytes(), path + ": read error in the .npy data");
    return t;
}

void save_npy(const std::string& path, const Tensor& t) {
    std::string shape_s = "(";
    for (size_t i = 0; i < t.shape.size(); ++i)
        shape_s += std::to_string(t.shape[i]) + (t.shape.size() == 1 ? "," : (i + 1 < t.shape.size() ? ", " : ""));
    shape_s += ")";
    std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape_s + ", }";
    size_t total = 10 + header.size() + 1;
    header.append((64 - total % 64) % 64, ' ');
    header.push_back('\n');
    const uint16_t len = static_cast<uint16_t>(header.size());
    const char prefix[10] = {
        '\x93', 'N', 'U', 'M', 'P', 'Y', 1, 0, static_cast<char>(len & 0xff), static_cast<char>(len >> 8)};
    write_file_atomic(path,
                      {std::string_view(prefix, 10), header,
                       std::string_view(reinterpret_cast<const char*>(t.ptr()), t.bytes())},
                      ".npy file");
}

Tensor random_tensor(std::vector<int64_t> shape, uint32_t seed, float lo, float hi) {
    Tensor t(std::move(shape));
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> dist(lo, hi);
    for (auto& v : t.data) v = dist(rng);
    return t;
}

}  // namespace offnet
