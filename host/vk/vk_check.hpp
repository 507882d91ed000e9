// Every VkResult is checked in every build type (no assert): a failure becomes an offnet::Error that
// names the call and the result.
#pragma once
#include <vulkan/vulkan.h>

#include <string>

#include "offnet/error.hpp"

namespace offnet::vk {

const char* result_name(VkResult r);

inline void check(VkResult r, const char* call) {
    if (r != VK_SUCCESS) throw Error(std::string("Vulkan call ") + call + " failed: " + result_name(r));
}

}  // namespace offnet::vk

#define OFFNET_VK(call) ::offnet::vk::check((call), #call)
