// The spec's state_dict lists (tests/fixtures/spec/state_dict_*.txt): "name<TAB>shape<TAB>dtype"
// lines, shape "AxBxC" or "scalar", '#' comments.
#pragma once
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace offnet::test {

// (name, shape as "AxBxC", "" for a scalar) in file order; empty when the file is missing.
inline std::vector<std::pair<std::string, std::string>> read_spec_entries(const std::string& file) {
    std::ifstream f(std::string(OFFNET_SOURCE_DIR) + "/tests/fixtures/spec/" + file);
    std::vector<std::pair<std::string, std::string>> out;
    for (std::string line; std::getline(f, line);) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream in(line);
        std::string name, shape;
        in >> name >> shape;
        out.emplace_back(name, shape == "scalar" ? "" : shape);
    }
    return out;
}

// "AxBxC" of a shape ("" for a scalar), as the lists write it.
inline std::string spec_shape(const std::vector<int64_t>& shape) {
    std::string s;
    for (int64_t d : shape) s += (s.empty() ? "" : "x") + std::to_string(d);
    return s;
}

}  // namespace offnet::test
