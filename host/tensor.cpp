#include "offnet/tensor.hpp"

#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "offnet/error.hpp"

namespace offnet {

int64_t shape_numel(const std::vector<int64_t>& shape) {
    int64_t n = 1;
    for (int64_t d : shape) {
        require(d >= 0, "tensor shape has a negative dimension: " + shape_to_string(shape));
        n *= d;
    }
    return n;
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
    require(shape_numel(shape) == numel(), "tensor data has " + std::to_string(data.size()) +
                                               " elements but shape " + shape_to_string(shape) + " needs " +
                                               std::to_string(shape_numel(shape)));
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
    require(shape_numel(new_shape) == numel(),
            "cannot reshape " + shape_str() + " to " + shape_to_string(new_shape));
    return Tensor(new_shape, data);
}

std::string Tensor::shape_str() const { return shape_to_string(shape); }

// ---- .npy -------------------------------------------------------------------------------------
// Format: "\x93NUMPY", major, minor, header length (u16 for v1, u32 for v2/3), then a Python dict
// literal {'descr': '<f4', 'fortran_order': False, 'shape': (a, b), } padded with spaces.

static std::string dict_value(const std::string& header, const std::string& key, const std::string& path) {
    auto k = header.find("'" + key + "'");
    require(k != std::string::npos, path + ": .npy header has no '" + key + "' entry");
    auto colon = header.find(':', k);
    require(colon != std::string::npos, path + ": malformed .npy header");
    size_t start = header.find_first_not_of(' ', colon + 1);
    size_t end;
    if (header[start] == '(') {
        end = header.find(')', start);
        require(end != std::string::npos, path + ": malformed .npy shape");
        return header.substr(start, end - start + 1);
    }
    end = header.find_first_of(",}", start);
    return header.substr(start, end - start);
}

Tensor load_npy(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    require(f.good(), path + ": cannot open .npy file");
    char magic[8];
    f.read(magic, 8);
    require(f.gcount() == 8 && std::memcmp(magic, "\x93NUMPY", 6) == 0, path + ": not a .npy file (bad magic)");
    uint32_t header_len = 0;
    if (magic[6] == 1) {
        unsigned char b[2];
        f.read(reinterpret_cast<char*>(b), 2);
        header_len = b[0] | (b[1] << 8);
    } else {
        unsigned char b[4];
        f.read(reinterpret_cast<char*>(b), 4);
        header_len = b[0] | (b[1] << 8) | (b[2] << 16) | (static_cast<uint32_t>(b[3]) << 24);
    }
    require(f.good() && header_len < (1u << 20), path + ": truncated .npy header");
    std::string header(header_len, '\0');
    f.read(header.data(), header_len);
    require(static_cast<uint32_t>(f.gcount()) == header_len, path + ": truncated .npy header");

    std::string descr = dict_value(header, "descr", path);
    require(descr == "'<f4'", path + ": .npy dtype is " + descr + ", expected '<f4' (float32 little-endian)");
    std::string fortran = dict_value(header, "fortran_order", path);
    require(fortran == "False", path + ": .npy is Fortran-ordered, expected C order");
    std::string shape_s = dict_value(header, "shape", path);
    std::vector<int64_t> shape;
    std::string inner = shape_s.substr(1, shape_s.size() - 2);
    std::stringstream ss(inner);
    std::string item;
    while (std::getline(ss, item, ',')) {
        size_t a = item.find_first_not_of(' ');
        if (a == std::string::npos) continue;
        try {
            shape.push_back(std::stoll(item.substr(a)));
        } catch (...) {
            throw Error(path + ": bad .npy shape " + shape_s);
        }
    }
    Tensor t(shape);
    f.read(reinterpret_cast<char*>(t.ptr()), static_cast<std::streamsize>(t.bytes()));
    require(static_cast<size_t>(f.gcount()) == t.bytes(),
            path + ": truncated .npy data: expected " + std::to_string(t.bytes()) + " bytes for shape " +
                t.shape_str());
    return t;
}

void save_npy(const std::string& path, const Tensor& t) {
    std::string shape_s = "(";
    for (size_t i = 0; i < t.shape.size(); ++i) shape_s += std::to_string(t.shape[i]) + (t.shape.size() == 1 ? "," : (i + 1 < t.shape.size() ? ", " : ""));
    shape_s += ")";
    std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape_s + ", }";
    size_t total = 10 + header.size() + 1;
    header.append((64 - total % 64) % 64, ' ');
    header.push_back('\n');
    std::ofstream f(path, std::ios::binary);
    require(f.good(), path + ": cannot open for writing");
    f.write("\x93NUMPY\x01\x00", 8);
    uint16_t len = static_cast<uint16_t>(header.size());
    char lb[2] = {static_cast<char>(len & 0xff), static_cast<char>(len >> 8)};
    f.write(lb, 2);
    f.write(header.data(), static_cast<std::streamsize>(header.size()));
    f.write(reinterpret_cast<const char*>(t.ptr()), static_cast<std::streamsize>(t.bytes()));
    require(f.good(), path + ": write failed");
}

Tensor random_tensor(std::vector<int64_t> shape, uint32_t seed, float lo, float hi) {
    Tensor t(std::move(shape));
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> dist(lo, hi);
    for (auto& v : t.data) v = dist(rng);
    return t;
}

}  // namespace offnet
