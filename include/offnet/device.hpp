// Device discovery and selection (public, Vulkan-free API).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "offnet/export.hpp"

OFFNET_PUBLIC_BEGIN
namespace offnet {

struct DeviceInfo {
    int index = 0;
    std::string name;
    std::string type;            // "discrete", "integrated", "virtual", "cpu", "other"
    std::string driver;          // driver name + info (VK 1.2 driver properties)
    std::string driver_name;     // e.g. "llvmpipe"
    std::string driver_info;     // e.g. "Mesa 22.3.6 (LLVM 15.0.6)"
    std::string driver_version;  // VkPhysicalDeviceProperties::driverVersion, decoded as its vendor packs it
    std::string api_version;     // e.g. "1.3.230"
    uint32_t vendor_id = 0, device_id = 0;
    uint32_t subgroup_size = 0;
    uint32_t max_shared_memory_bytes = 0;
    uint64_t max_storage_buffer_range = 0;
    uint32_t max_workgroup_invocations = 0;
    uint32_t max_texel_buffer_elements = 0;  // the texel-buffer views the GEMM and conv kernels read through
    bool timestamps = false;                 // timestampComputeAndGraphics (per-op device times)
    bool fp16_arithmetic = false;            // shaderFloat16
    bool fp16_storage = false;               // storageBuffer16BitAccess
    bool int64 = false;                      // shaderInt64 (enabled when present: the GEMM's paired stores)
    // The limits the engine uses: "device" (its own) or "minimum" (DeviceOptions::limits; the
    // figures above are then the clamped ones).
    std::string limits = "device";
    uint32_t max_push_constants_bytes = 0;
    uint32_t max_per_stage_storage_buffers = 0;
};

std::vector<DeviceInfo> list_devices();

// Validation messages that arrived while an Engine was being destroyed (objects it leaked): no
// later call is left to fail with them, so a caller that wants them to fail its run (a test
// harness, e.g. python/tests/conftest.py) takes them here. Clears them.
std::vector<std::string> take_teardown_validation_messages();

// Kernel variant choices that are otherwise automatic (per shape and device): for benchmarks that
// compare variants, and for tests that must run a variant the current shapes never pick. 0 / ""
// = automatic. A CommandSequence records which variants it dispatched, so a test can assert that
// the one it forced ran. (The offnet CLI maps OFFNET_LINEAR_BLOCK=RxC, OFFNET_ATTENTION_QUERIES=Q
// and OFFNET_PERTURB=linear|unpool-error onto it; the library reads no environment for these.)
struct KernelTuning {
    uint32_t gemm_block_rows = 0;    // GEMM register block (rows x vec4 columns per invocation), one
    uint32_t gemm_block_col4 = 0;    // that shaders/variants.txt builds: 8x2, 4x4, 8x4, 16x2, 16x4
    uint32_t attention_queries = 0;  // query rows per attention invocation: 4, 8 or 16 at head dim 64, 1-8 otherwise
    std::string perturb;             // "linear": a deliberately wrong GEMM (tests that validate catches a bad kernel);
                                     // "unpool-error": the max-unpool conv (FuseNet only) throws offnet::Error;
                                     // "division": the sensor shaders' driver division 2 ULP off (their
                                     // `_sloppy_division` twins: tests that results do not depend on it)
    std::string gemm_formulation;    // linear-only probes of bench --ops: "mul-add" (no fma()) or "subgroup-a"
                                     // (A broadcast across the subgroup; lavapipe only); needs a 16x2 or 16x4 block
    // How kernels read their tensor inputs: "" = per dispatch (texel buffers where every view fits
    // the device's maxTexelBufferElements and format support, else the `_ssbo` storage-buffer form),
    // "texel" or "storage" to force one (a texel view past the limit is then an error).
    std::string input_binding;
    // Register-block forms: "" = per device (the large unrolled blocks on lavapipe, where they were
    // measured; the compact ones elsewhere: other compilers need not digest them, and SwiftShader's
    // took over 5.6 GB on them), "large" or "compact" to force one.
    std::string register_blocks;
    // Form of the CNNs' 3x3 stride-1 convs: "" = per layer, as `offnet bench --ops --op conv3x3`
    // measured on lavapipe (model/blocks/device_conv.cpp); "direct" (the implicit GEMM everywhere),
    // "winograd23" or "winograd43" (Winograd F(2x2, 3x3) or F(4x4, 3x3) wherever it applies).
    // Chosen at load.
    std::string conv3x3;
};

// Options for opening a device. `selector`: "" = default choice (first discrete GPU, else
// integrated, else any other, lavapipe last), a decimal index into list_devices(), or a
// case-insensitive substring of the device name. Unknown selector -> offnet::Error.
// What the engine takes the device to offer. "" or "device": its own limits and features;
// "minimum": only what Vulkan 1.1 requires of every device (maxTexelBufferElements 65536,
// maxStorageBufferRange 2^27, 16 KiB shared memory, 128 invocations a workgroup and 128 x 128 x 64
// per dimension, 128 bytes of push constants, no fp16, int8, int64, 16-bit storage or subgroup
// size control), so that every fallback runs on any device. OFFNET_DEVICE_LIMITS=minimum sets it
// where this is "".
struct DeviceOptions {
    std::string selector;
    bool validation = false;  // Vulkan validation layers; also on when OFFNET_VALIDATE=1
    KernelTuning tuning;      // every CommandSequence on the device starts with it
    std::string limits;       // "", "device" or "minimum" (above)
    // How long one submission may run before the engine calls the device hung (an Error, never a
    // hang). 0: OFFNET_FENCE_TIMEOUT_S where set, else 600 s. A slow software device needs more:
    // SwiftShader runs OFF-Net b2 at 1280x704 in about 8 minutes a frame on 2 cores.
    double fence_timeout_s = 0;
};

}  // namespace offnet
OFFNET_PUBLIC_END
