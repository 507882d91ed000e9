// Embedded SPIR-V shaders by variant name (generated at build time by cmake/shaders.cmake).
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace offnet {

struct ShaderBlob {
    const char* name;
    const uint32_t* code;
    size_t size_bytes;
};

const ShaderBlob* find_shader(const std::string& name);  // nullptr when unknown
std::vector<std::string> shader_names();

}  // namespace offnet
