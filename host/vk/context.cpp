#include "host/vk/context.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cstring>

#include "offnet/error.hpp"

#include "host/vk/vk_check.hpp"

namespace offnet::vk {
namespace {

const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

bool env_flag(const char* name) {
    const char* v = std::getenv(name);
    return v && *v && std::strcmp(v, "0") != 0;
}

bool has_layer(const char* name) {
    uint32_t n = 0;
    OFFNET_VK(vkEnumerateInstanceLayerProperties(&n, nullptr));
    std::vector<VkLayerProperties> layers(n);
    OFFNET_VK(vkEnumerateInstanceLayerProperties(&n, layers.data()));
    for (auto& l : layers)
        if (std::strcmp(l.layerName, name) == 0) return true;
    return false;
}

std::string version_string(uint32_t v) {
    return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) + "." +
           std::to_string(VK_API_VERSION_PATCH(v));
}

// driverVersion's encoding is the vendor's: NVIDIA packs 10.8.8.6 bits; Mesa and most others use
// the Vulkan triple without its variant bits.
std::string driver_version_string(uint32_t vendor, uint32_t v) {
    if (vendor == 0x10DE)
        return std::to_string(v >> 22) + "." + std::to_string((v >> 14) & 0xFF) + "." + std::to_string((v >> 6) & 0xFF);
    return std::to_string(v >> 22) + "." + std::to_string((v >> 12) & 0x3FF) + "." + std::to_string(v & 0xFFF);
}

const char* type_name(VkPhysicalDeviceType t) {
    switch (t) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
        case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
        default: return "other";
    }
}

// Preference order for the default device: discrete, integrated, virtual, other, cpu (lavapipe).
int type_rank(VkPhysicalDeviceType t) {
    switch (t) {
        case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 0;
        case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 1;
        case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
        case VK_PHYSICAL_DEVICE_TYPE_CPU: return 4;
        default: return 3;
    }
}

DeviceInfo describe(VkPhysicalDevice pd, int index) {
    VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
    VkPhysicalDeviceSubgroupProperties subgroup{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
    subgroup.pNext = &driver;
    VkPhysicalDeviceProperties2 props2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
    props2.pNext = &subgroup;
    vkGetPhysicalDeviceProperties2(pd, &props2);
    VkPhysicalDeviceShaderFloat16Int8Features f16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_FLOAT16_INT8_FEATURES};
    VkPhysicalDevice16BitStorageFeatures s16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
    f16.pNext = &s16;
    VkPhysicalDeviceFeatures2 feats2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
    feats2.pNext = &f16;
    vkGetPhysicalDeviceFeatures2(pd, &feats2);
    const auto& p = props2.properties;
    DeviceInfo info;
    info.index = index;
    info.name = p.deviceName;
    info.type = type_name(p.deviceType);
    info.driver = std::string(driver.driverName) + " " + driver.driverInfo;
    info.driver_name = driver.driverName;
    info.driver_info = driver.driverInfo;
    info.driver_version = driver_version_string(p.vendorID, p.driverVersion);
    info.api_version = version_string(p.apiVersion);
    info.vendor_id = p.vendorID;
    info.device_id = p.deviceID;
    info.subgroup_size = subgroup.subgroupSize;
    info.max_shared_memory_bytes = p.limits.maxComputeSharedMemorySize;
    info.max_storage_buffer_range = p.limits.maxStorageBufferRange;
    info.max_workgroup_invocations = p.limits.maxComputeWorkGroupInvocations;
    info.max_texel_buffer_elements = p.limits.maxTexelBufferElements;
    info.timestamps = p.limits.timestampComputeAndGraphics == VK_TRUE;
    info.fp16_arithmetic = f16.shaderFloat16;
    info.fp16_storage = s16.storageBuffer16BitAccess;
    info.int64 = feats2.features.shaderInt64;
    info.max_push_constants_bytes = p.limits.maxPushConstantsSize;
    info.max_per_stage_storage_buffers = p.limits.maxPerStageDescriptorStorageBuffers;
    return info;
}

// What Vulkan 1.1 requires of every device (the spec's "Required Limits" table): the engine
// sees no more than this in DeviceOptions::limits = "minimum". Descriptor counts stay the device's.
void clamp_to_minimum(VkPhysicalDeviceLimits& lim) {
    auto at_most = [](auto& value, auto minimum) {
        if (value > minimum) value = minimum;
    };
    at_most(lim.maxTexelBufferElements, 65536u);
    at_most(lim.maxStorageBufferRange, 1u << 27);
    at_most(lim.maxComputeSharedMemorySize, 16384u);
    at_most(lim.maxComputeWorkGroupInvocations, 128u);
    at_most(lim.maxComputeWorkGroupSize[0], 128u);
    at_most(lim.maxComputeWorkGroupSize[1], 128u);
    at_most(lim.maxComputeWorkGroupSize[2], 64u);
    at_most(lim.maxComputeWorkGroupCount[0], 65535u);
    at_most(lim.maxComputeWorkGroupCount[1], 65535u);
    at_most(lim.maxComputeWorkGroupCount[2], 65535u);
    at_most(lim.maxPushConstantsSize, 128u);
    // The largest alignments the spec allows a device to require.
    if (lim.minStorageBufferOffsetAlignment < 256) lim.minStorageBufferOffsetAlignment = 256;
    if (lim.minTexelBufferOffsetAlignment < 256) lim.minTexelBufferOffsetAlignment = 256;
}

void apply_minimum(DeviceInfo& info, VkPhysicalDeviceLimits& lim) {
    clamp_to_minimum(lim);
    info.limits = "minimum";
    info.max_texel_buffer_elements = lim.maxTexelBufferElements;
    info.max_storage_buffer_range = lim.maxStorageBufferRange;
    info.max_shared_memory_bytes = lim.maxComputeSharedMemorySize;
    info.max_workgroup_invocations = lim.maxComputeWorkGroupInvocations;
    info.max_push_constants_bytes = lim.maxPushConstantsSize;
    info.fp16_arithmetic = false;
    info.fp16_storage = false;
    info.int64 = false;
}

// DeviceOptions::limits, or OFFNET_DEVICE_LIMITS where that is empty: "device" or "minimum".
std::string limits_mode(const std::string& option) {
    std::string mode = option;
    if (mode.empty()) {
        const char* env = std::getenv("OFFNET_DEVICE_LIMITS");
        mode = env ? env : "";
    }
    if (mode.empty() || mode == "device") return "device";
    if (mode == "minimum") return mode;
    throw InvalidArgument("device limits '" + mode + "' are unknown (expected 'device' or 'minimum'; from " +
                          (option.empty() ? "OFFNET_DEVICE_LIMITS" : "DeviceOptions::limits") + ")");
}

// DeviceOptions::fence_timeout_s, or OFFNET_FENCE_TIMEOUT_S where that is 0, else 600 s; in ns.
uint64_t resolve_fence_timeout_ns(double option) {
    double seconds = option;
    std::string from = "DeviceOptions::fence_timeout_s";
    if (seconds == 0) {
        const char* env = std::getenv("OFFNET_FENCE_TIMEOUT_S");
        if (!env || !*env) return 600ull * 1000 * 1000 * 1000;
        from = "OFFNET_FENCE_TIMEOUT_S";
        char* end = nullptr;
        seconds = std::strtod(env, &end);
        if (end == env || *end != '\0') seconds = -1;
    }
    // Up to a week: longer is no bound at all, and the nanoseconds must fit in 64 bits.
    if (!(seconds > 0 && seconds <= 7 * 24 * 3600.0))
        throw InvalidArgument("fence timeout from " + from + " must be a number of seconds in (0, 604800]");
    return static_cast<uint64_t>(seconds * 1e9);
}

// What the engine cannot do without, checked once when the device opens: the error names the
// device and the missing limit (after "minimum" clamping, which never goes below these).
void require_engine_minimum(const DeviceInfo& info, const VkPhysicalDeviceLimits& lim) {
    const std::string dev = "device '" + info.name + "' (" + info.driver + ")";
    auto need = [&](bool ok, const std::string& what) {
        if (!ok) throw Error(dev + " cannot run offnet-vk: " + what);
    };
    need(lim.maxStorageBufferRange >= (1u << 27), "maxStorageBufferRange is " +
                                                      std::to_string(lim.maxStorageBufferRange) +
                                                      " bytes, below Vulkan's required 134217728");
    need(lim.maxComputeWorkGroupInvocations >= 128 && lim.maxComputeWorkGroupSize[0] >= 128,
         "it runs at most " + std::to_string(lim.maxComputeWorkGroupInvocations) + " invocations a workgroup (" +
             std::to_string(lim.maxComputeWorkGroupSize[0]) + " along x); the kernels use 128");
    need(lim.maxPushConstantsSize >= 128,
         "maxPushConstantsSize is " + std::to_string(lim.maxPushConstantsSize) + " bytes; the kernels need 128");
    need(lim.maxPerStageDescriptorStorageBuffers >= 4,
         "maxPerStageDescriptorStorageBuffers is " + std::to_string(lim.maxPerStageDescriptorStorageBuffers));
}

// lavapipe reads LP_NATIVE_VECTOR_WIDTH without checking it: 7 crashes inside Mesa. Any value
// but its three widths is refused here, before any driver loads.
void require_valid_lavapipe_width() {
    const char* v = std::getenv("LP_NATIVE_VECTOR_WIDTH");
    if (!v || !*v) return;
    const std::string w = v;
    if (w != "128" && w != "256" && w != "512")
        throw InvalidArgument("LP_NATIVE_VECTOR_WIDTH='" + printable(w) +
                              "': expected 128, 256 or 512 (lavapipe's vector width in bits), or unset");
}

VkInstance create_instance(bool validation, bool debug_utils) {
    require_valid_lavapipe_width();
    VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
    app.pApplicationName = "offnet";
    app.pEngineName = "offnet-vk";
    app.apiVersion = VK_API_VERSION_1_2;
    VkInstanceCreateInfo ci{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
    ci.pApplicationInfo = &app;
    std::vector<const char*> layers, exts;
    if (validation) layers.push_back(kValidationLayer);
    if (debug_utils) exts.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    ci.enabledLayerCount = static_cast<uint32_t>(layers.size());
    ci.ppEnabledLayerNames = layers.data();
    ci.enabledExtensionCount = static_cast<uint32_t>(exts.size());
    ci.ppEnabledExtensionNames = exts.data();
    VkInstance inst = VK_NULL_HANDLE;
    VkResult r = vkCreateInstance(&ci, nullptr, &inst);
    if (r == VK_ERROR_INCOMPATIBLE_DRIVER)
        throw Error("no Vulkan 1.2 driver found (install mesa-vulkan-drivers for lavapipe, or a GPU driver)");
    check(r, "vkCreateInstance");
    return inst;
}

std::vector<VkPhysicalDevice> physical_devices(VkInstance inst) {
    uint32_t n = 0;
    OFFNET_VK(vkEnumeratePhysicalDevices(inst, &n, nullptr));
    std::vector<VkPhysicalDevice> pds(n);
    OFFNET_VK(vkEnumeratePhysicalDevices(inst, &n, pds.data()));
    return pds;
}

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
    return s;
}

int choose_device(const std::vector<DeviceInfo>& infos, const std::vector<VkPhysicalDevice>& pds,
                  const std::string& selector) {
    if (infos.empty()) throw Error("no Vulkan device found (install mesa-vulkan-drivers for lavapipe)");
    if (selector.empty()) {
        int best = 0;
        VkPhysicalDeviceProperties pb;
        vkGetPhysicalDeviceProperties(pds[0], &pb);
        for (size_t i = 1; i < pds.size(); ++i) {
            VkPhysicalDeviceProperties p;
            vkGetPhysicalDeviceProperties(pds[i], &p);
            if (type_rank(p.deviceType) < type_rank(pb.deviceType)) {
                best = static_cast<int>(i);
                pb = p;
            }
        }
        return best;
    }
    bool numeric = std::all_of(selector.begin(), selector.end(), [](unsigned char c) { return std::isdigit(c); });
    std::string known;
    for (auto& d : infos) known += "\n  " + std::to_string(d.index) + ": " + d.name;
    if (numeric) {
        int idx = std::stoi(selector);
        if (idx < 0 || idx >= static_cast<int>(infos.size()))
            throw DeviceNotFound("device index " + selector + " does not exist; devices are:" + known);
        return idx;
    }
    for (auto& d : infos)
        if (lower(d.name).find(lower(selector)) != std::string::npos) return d.index;
    throw DeviceNotFound("no device name contains '" + selector + "'; devices are:" + known);
}

}  // namespace

std::vector<DeviceInfo> VulkanContext::enumerate() {
    VkInstance inst = create_instance(false, false);
    std::vector<DeviceInfo> out;
    try {
        auto pds = physical_devices(inst);
        const bool minimum = limits_mode("") == "minimum";
        for (size_t i = 0; i < pds.size(); ++i) {
            out.push_back(describe(pds[i], static_cast<int>(i)));
            if (minimum) {
                VkPhysicalDeviceProperties p;
                vkGetPhysicalDeviceProperties(pds[i], &p);
                apply_minimum(out.back(), p.limits);
            }
        }
    } catch (...) {
        vkDestroyInstance(inst, nullptr);
        throw;
    }
    vkDestroyInstance(inst, nullptr);
    return out;
}

VulkanContext::VulkanContext(const DeviceOptions& options)
    : tuning_(options.tuning), fence_timeout_ns_(resolve_fence_timeout_ns(options.fence_timeout_s)) {
    validation_ = options.validation || env_flag("OFFNET_VALIDATE");
    if (validation_ && !has_layer(kValidationLayer))
        throw Error("validation requested (OFFNET_VALIDATE=1 or tests) but VK_LAYER_KHRONOS_validation is not "
                    "installed (Debian package vulkan-validationlayers)");
    instance_ = create_instance(validation_, validation_);
    try {
        if (validation_) {
            VkDebugUtilsMessengerCreateInfoEXT mci{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
            mci.messageSeverity =
                VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
            mci.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                              VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                              VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
            mci.pfnUserCallback = &VulkanContext::on_message;
            mci.pUserData = this;
            auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
                vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
            if (!create) throw Error("validation layer loaded but vkCreateDebugUtilsMessengerEXT is missing");
            OFFNET_VK(create(instance_, &mci, nullptr, &messenger_));
        }
        auto pds = physical_devices(instance_);
        std::vector<DeviceInfo> infos;
        for (size_t i = 0; i < pds.size(); ++i) infos.push_back(describe(pds[i], static_cast<int>(i)));
        int chosen = choose_device(infos, pds, options.selector);
        physical_ = pds[static_cast<size_t>(chosen)];
        info_ = infos[static_cast<size_t>(chosen)];
        vkGetPhysicalDeviceProperties(physical_, &props_);
        vkGetPhysicalDeviceMemoryProperties(physical_, &mem_props_);
        if (limits_mode(options.limits) == "minimum") apply_minimum(info_, props_.limits);
        require_engine_minimum(info_, props_.limits);
        if (props_.apiVersion < VK_API_VERSION_1_1)
            throw Error("device '" + info_.name + "' supports Vulkan " + info_.api_version + ", need >= 1.1");

        uint32_t nq = 0;
        vkGetPhysicalDeviceQueueFamilyProperties(physical_, &nq, nullptr);
        std::vector<VkQueueFamilyProperties> qf(nq);
        vkGetPhysicalDeviceQueueFamilyProperties(physical_, &nq, qf.data());
        bool found = false;
        for (uint32_t i = 0; i < nq && !found; ++i) {
            if (qf[i].queueFlags & VK_QUEUE_COMPUTE_BIT) {
                queue_family_ = i;
                found = true;
                timestamps_ = qf[i].timestampValidBits > 0 && props_.limits.timestampComputeAndGraphics;
            }
        }
        if (!found) throw Error("device '" + info_.name + "' has no compute queue");
        float prio = 1.0f;
        VkDeviceQueueCreateInfo qci{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
        qci.queueFamilyIndex = queue_family_;
        qci.queueCount = 1;
        qci.pQueuePriorities = &prio;
        VkDeviceCreateInfo dci{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
        dci.queueCreateInfoCount = 1;
        dci.pQueueCreateInfos = &qci;
        // shaderInt64 where the device has it: the GEMM stores two output texels as one 32-byte
        // u64vec4 (gemm_vec4.comp, PAIR_STORE); without it the dispatcher stores them one by one.
        VkPhysicalDeviceFeatures enabled{};
        enabled.shaderInt64 = info_.int64 ? VK_TRUE : VK_FALSE;
        dci.pEnabledFeatures = &enabled;
        OFFNET_VK(vkCreateDevice(physical_, &dci, nullptr, &device_));
        vkGetDeviceQueue(device_, queue_family_, 0, &queue_);
    } catch (...) {
        if (device_) vkDestroyDevice(device_, nullptr);
        if (messenger_) {
            auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
                vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
            if (destroy) destroy(instance_, messenger_, nullptr);
        }
        vkDestroyInstance(instance_, nullptr);
        throw;
    }
}

namespace {
// Process-wide: the contexts they came from are gone.
std::mutex& teardown_mutex() {
    static std::mutex m;
    return m;
}
std::vector<std::string>& teardown_messages() {
    static std::vector<std::string> m;
    return m;
}
}  // namespace

VulkanContext::~VulkanContext() {
    if (device_) {
        vkDeviceWaitIdle(device_);  // its result does not matter: the device goes either way
        vkDestroyDevice(device_, nullptr);
    }
    {
        std::lock_guard<std::mutex> lock(messages_mutex_);
        if (!messages_.empty()) {
            std::lock_guard<std::mutex> keep(teardown_mutex());
            for (auto& m : messages_) teardown_messages().push_back(std::move(m));
            messages_.clear();
        }
    }
    if (messenger_) {
        auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
        if (destroy) destroy(instance_, messenger_, nullptr);
    }
    if (instance_) vkDestroyInstance(instance_, nullptr);
}

VKAPI_ATTR VkBool32 VKAPI_CALL VulkanContext::on_message(VkDebugUtilsMessageSeverityFlagBitsEXT,
                                                         VkDebugUtilsMessageTypeFlagsEXT,
                                                         const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
    auto* self = static_cast<VulkanContext*>(user);
    std::lock_guard<std::mutex> lock(self->messages_mutex_);
    self->messages_.emplace_back(data && data->pMessage ? data->pMessage : "(empty validation message)");
    return VK_FALSE;  // never abort the call: the message becomes an Error at the next sync point
}

std::vector<std::string> VulkanContext::take_teardown_validation_messages() {
    std::lock_guard<std::mutex> lock(teardown_mutex());
    std::vector<std::string> out;
    out.swap(teardown_messages());
    return out;
}

void VulkanContext::require_not_lost(const std::string& doing) const {
    if (lost())
        throw DeviceLost("Vulkan device '" + info_.name + "' was lost (VK_ERROR_DEVICE_LOST) earlier: cannot go on " +
                         doing + "; destroy this engine and create a new one");
}

void VulkanContext::device_lost(const std::string& doing) {
    lost_.store(true);
    throw DeviceLost("Vulkan device '" + info_.name + "' was lost (VK_ERROR_DEVICE_LOST) while " + doing +
                     "; this engine cannot be used any more: destroy it and create a new one");
}

size_t VulkanContext::validation_message_count() {
    std::lock_guard<std::mutex> lock(messages_mutex_);
    return messages_.size();
}

void VulkanContext::throw_if_validation_failed() {
    std::vector<std::string> msgs;
    {
        std::lock_guard<std::mutex> lock(messages_mutex_);
        msgs.swap(messages_);
    }
    if (msgs.empty()) return;
    std::string all = "Vulkan validation reported " + std::to_string(msgs.size()) + " message(s):";
    for (auto& m : msgs) all += "\n  " + m;
    throw Error(all);
}

}  // namespace offnet::vk

namespace offnet {
std::vector<DeviceInfo> list_devices() { return vk::VulkanContext::enumerate(); }
std::vector<std::string> take_teardown_validation_messages() {
    return vk::VulkanContext::take_teardown_validation_messages();
}
}  // namespace offnet

namespace offnet::vk {

void VulkanContext::submit(const VkSubmitInfo& info, VkFence fence) {
    require_not_lost("submitting GPU work");
    VkResult r;
    {
        std::lock_guard<std::mutex> lock(queue_mutex_);
        r = vkQueueSubmit(queue_, 1, &info, fence);
    }
    if (r == VK_ERROR_DEVICE_LOST) device_lost("submitting GPU work");
    check(r, "vkQueueSubmit");
}

bool VulkanContext::supports_uniform_texel_format(VkFormat format) {
    std::lock_guard<std::mutex> lock(texel_format_mutex_);
    auto it = texel_format_support_.find(format);
    if (it != texel_format_support_.end()) return it->second;
    VkFormatProperties fp{};
    vkGetPhysicalDeviceFormatProperties(physical_, format, &fp);
    const bool ok = (fp.bufferFeatures & VK_FORMAT_FEATURE_UNIFORM_TEXEL_BUFFER_BIT) != 0;
    texel_format_support_[format] = ok;
    return ok;
}

}  // namespace offnet::vk
