// Checkpoint readers (torch zip, legacy torch.save, safetensors) and the OFF-Net entry list / config
// checks. Fixtures: tests/fixtures/checkpoint (made by scripts/golden/make_checkpoint_fixtures.py) and
// tests/fixtures/spec (copies of the spec's state_dict_mit_b*.txt). The full-size b1 checkpoint is
// generated at test time by scripts/golden/make_net_golden.py (needs /usr/bin/python3 with torch).
#include <gtest/gtest.h>

#include "support/error_of.hpp"
#include "support/golden.hpp"
#include "support/golden_skip.hpp"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <unistd.h>

#include "model/fusenet/fusenet_arch.hpp"
#include "model/sne_roadseg/roadseg_arch.hpp"
#include "offnet/checkpoint.hpp"
#include "offnet/error.hpp"
#include "offnet/model.hpp"
#include "offnet/net_config.hpp"

#ifndef OFFNET_SOURCE_DIR
#define OFFNET_SOURCE_DIR "."
#endif
#ifndef OFFNET_PYTHON
#define OFFNET_PYTHON "/usr/bin/python3"  // the Debian python with torch, not a pyenv shim
#endif

namespace {

using namespace offnet;

const std::string kSource = OFFNET_SOURCE_DIR;
const std::string kFixtures = kSource + "/tests/fixtures/checkpoint/";
const std::string kSpec = kSource + "/tests/fixtures/spec/";

std::string temp_path(const std::string& name) {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir ? dir : "/tmp") + "/offnet_test_ckpt_" + std::to_string(::getpid()) + "_" + name;
}

using test::error_of;

#define EXPECT_ERROR_MENTIONS(expr, ...)                                                                   \
    do {                                                                                                   \
        std::string msg_ = error_of([&] { (void)(expr); });                                                \
        ASSERT_FALSE(msg_.empty()) << #expr " did not throw offnet::Error";                                \
        for (const char* want_ : {__VA_ARGS__})                                                            \
            EXPECT_NE(msg_.find(want_), std::string::npos) << "message: " << msg_ << "\nlacks: " << want_; \
    } while (0)

std::string read_bytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
}

void write_bytes(const std::string& path, const std::string& bytes) {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string safetensors_file(const std::string& header, const std::string& data) {
    std::string out(8, '\0');
    for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((header.size() >> (8 * i)) & 0xff);
    return out + header + data;
}

void expect_same(const StateDict& a, const StateDict& b) {
    ASSERT_EQ(a.tensors.size(), b.tensors.size());
    ASSERT_EQ(a.int64s.size(), b.int64s.size());
    for (const auto& [name, t] : a.tensors) {
        auto it = b.tensors.find(name);
        ASSERT_NE(it, b.tensors.end()) << name;
        EXPECT_EQ(t.shape, it->second.shape) << name;
        EXPECT_EQ(t.data, it->second.data) << name;
    }
    for (const auto& [name, v] : a.int64s) {
        auto it = b.int64s.find(name);
        ASSERT_NE(it, b.int64s.end()) << name;
        EXPECT_EQ(v, it->second) << name;
        EXPECT_EQ(a.int64_shape(name), b.int64_shape(name)) << name;
    }
}

// ---- torch zip reader ---------------------------------------------------------------------------

TEST(TorchCheckpoint, ReadsViewsOffsetsSharedStoragesAndScalars) {
    StateDict sd = load_torch_checkpoint(kFixtures + "good.pth");
    StateDict expected = load_safetensors(kFixtures + "good_expected.safetensors");
    expect_same(sd, expected);

    const Tensor& w = sd.tensors.at("w");
    const Tensor& wt = sd.tensors.at("wt");
    ASSERT_EQ(w.shape, (std::vector<int64_t>{3, 4}));
    ASSERT_EQ(wt.shape, (std::vector<int64_t>{4, 3}));
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j) EXPECT_EQ(w.data[i * 4 + j], wt.data[j * 3 + i]);
    EXPECT_EQ(wt.data, load_npy(kFixtures + "good_wt.npy").data);
    const Tensor& sub = sd.tensors.at("sub");
    ASSERT_EQ(sub.shape, (std::vector<int64_t>{2, 2}));
    EXPECT_EQ(sub.data, (std::vector<float>{w.data[6], w.data[7], w.data[10], w.data[11]}));
    EXPECT_EQ(sd.tensors.at("col").data, (std::vector<float>{w.data[1], w.data[5], w.data[9]}));
    EXPECT_TRUE(sd.tensors.at("scalar").shape.empty());
    EXPECT_EQ(sd.tensors.at("scalar").data, std::vector<float>{2.5f});
    EXPECT_EQ(sd.tensors.at("empty").shape, (std::vector<int64_t>{0, 4}));
    EXPECT_EQ(sd.int64s.at("n.num_batches_tracked"), std::vector<int64_t>{123456789012});
    EXPECT_TRUE(sd.int64_shape("n.num_batches_tracked").empty());
    EXPECT_EQ(sd.int64s.at("ids"), (std::vector<int64_t>{-3, 0, 7}));
    EXPECT_EQ(sd.tensors.at("many.69.weight").data, (std::vector<float>{69.f, 69.f}));
}

TEST(TorchCheckpoint, UnwrapsStateDictAndStripsModulePrefix) {
    expect_same(load_torch_checkpoint(kFixtures + "wrapped.pth"), load_torch_checkpoint(kFixtures + "good.pth"));
}

TEST(TorchCheckpoint, LoadCheckpointSniffsTheFormat) {
    expect_same(load_checkpoint(kFixtures + "good.pth"), load_checkpoint(kFixtures + "good_expected.safetensors"));
}

TEST(TorchCheckpoint, DamagedFilesGiveClearErrors) {
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "does_not_exist.pth"), "does_not_exist.pth", "no such file");
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "truncated.pth"), "truncated.pth", "zip");
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "no_pickle.pth"), "no_pickle.pth", "data.pkl");
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "float64.pth"), "float64.pth", "'bad.weight'", "float64");
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "short_storage.pth"), "short_storage.pth", "'w'", "is 20 bytes",
                          "need 48");
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "legacy.pth"), "legacy.pth", "legacy", "truncated");
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "whole_module.pth"), "forbidden global", "Linear",
                          "state_dict()");
}

TEST(TorchCheckpoint, RefusesForbiddenGlobalsWithoutRunningThem) {
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "evil_global.pth"), "forbidden global 'os system'",
                          "evil_global.pth");
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "evil_stack_global.pth"), "forbidden global 'builtins eval'",
                          "evil_stack_global.pth");
}

// Files a few hundred bytes long that would make gigabytes: each is refused before the copies are
// made, with the entry named.
TEST(TorchCheckpoint, RefusesAmplifyingViewsAndValueFloods) {
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "stride0.pth"), "stride0.pth", "'w'", "1000x1000",
                          "addresses some elements twice");
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "overlapping_view.pth"), "'w'", "strides 1x1",
                          "addresses some elements twice");
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "tied_flood.pth"), "tied_flood.pth", "share one storage");
    // A legacy file whose object pickle is 2.5M empty tuples (past the reader's 2^21 values), made
    // here rather than committed: the magic number, protocol 1001, sys_info, then the flood.
    const std::string flood = temp_path("tuple_flood.pth");
    write_bytes(flood, read_bytes(kFixtures + "legacy.pth") + std::string("\x80\x02M\xe9\x03.", 6) +
                           std::string("\x80\x02}X\x0d\x00\x00\x00little_endian\x88s.", 24) +
                           std::string(2500000, ')') + ".");
    EXPECT_ERROR_MENTIONS(load_checkpoint(flood), "tuple_flood.pth", "object pickle", "value flood");
    std::remove(flood.c_str());
}

TEST(TorchCheckpoint, NonFiniteWeightsAreErrorsNamingEntryAndIndex) {
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "nan_weight.pth"), "nan_weight.pth", "entry 'w'", "NaN",
                          "[1, 0]");
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "inf_weight.pth"), "entry 'w'", "inf", "[1]");
}

// The architecture check runs on names and shapes before any entry's data is read: a file of
// another model is refused as such even where its data is damaged (short_storage.pth's storage is
// cut), and every architecture is identified from shapes alone exactly as from the full entries.
TEST(TorchCheckpoint, EntryCheckSeesShapesBeforeAnyDataIsRead) {
    const EntryCheck identify = [](const StateDict& shapes) { identify_model(shapes); };
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "short_storage.pth", identify), "short_storage.pth",
                          "matches no known architecture");
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "short_storage.pth"), "is 20 bytes");  // without: the data error
    for (const std::string& arch : known_architectures()) {
        SCOPED_TRACE(arch);
        const StateDict full = random_model_state(arch, 1);
        StateDict shapes = full;
        for (auto& [name, t] : shapes.tensors) t.data.clear();
        for (auto& [name, v] : shapes.int64s) {
            shapes.int64_shapes[name] = full.int64_shape(name);
            v.clear();
        }
        const ModelInfo a = identify_model(full), b = identify_model(shapes);
        EXPECT_EQ(a.architecture, b.architecture);
        EXPECT_EQ(a.parameters, b.parameters);
        EXPECT_EQ(a.num_classes, b.num_classes);
    }
    int calls = 0;
    const StateDict sd = load_checkpoint(kFixtures + "good.pth", [&](const StateDict& shapes) {
        ++calls;
        EXPECT_EQ(shapes.tensors.at("wt").shape, (std::vector<int64_t>{4, 3}));
        EXPECT_TRUE(shapes.tensors.at("wt").data.empty());
        EXPECT_TRUE(shapes.int64_shape("n.num_batches_tracked").empty());
    });
    EXPECT_EQ(calls, 1);
    EXPECT_EQ(sd.tensors.at("wt").data.size(), 12u);
}

// The registry row's fields the tools and Python read instead of branching on the kind
// (cmake/check_layers.cmake refuses such a branch under apps/ and python/): every architecture
// has them, and --variant takes its short name back to the same architecture. architecture_info()
// reads entry shapes only (no weights are made: this runs under ASan too).
TEST(NetConfig, EveryArchitectureNamesWhatItCanDo) {
    struct Row {
        const char* architecture;
        const char *short_name, *family, *paper_name;
        bool fp16, sparse_by_default, kitti_mask;
    };
    const Row rows[] = {
        {"offnet-b1", "b1", "offnet", "OFF-Net", true, false, false},
        {"offnet-b2", "b2", "offnet", "OFF-Net", true, false, false},
        {"offnet-b3", "b3", "offnet", "OFF-Net", true, false, false},
        {"offnet-b4", "b4", "offnet", "OFF-Net", true, false, false},
        {"offnet-b5", "b5", "offnet", "OFF-Net", true, false, false},
        {"offnet-b2-s1", "b2-s1", "offnet", "OFF-Net 1 stage", true, false, false},
        {"offnet-b2-s2", "b2-s2", "offnet", "OFF-Net 2 stages", true, false, false},
        {"offnet-b2-s3", "b2-s3", "offnet", "OFF-Net 3 stages", true, false, false},
        {"offnet-b2-sum", "b2-sum", "offnet", "OFF-Net summed", true, false, false},
        {"offnet-b2-depth", "b2-depth", "offnet", "OFF-Net RGB + sparse depth", true, true, false},
        {"sne-roadseg", "sne-roadseg", "sne-roadseg", "SNE-RoadSeg", true, false, true},
        {"roadseg-depth", "roadseg-depth", "roadseg-depth", "RoadSeg (depth input)", true, false, false},
        {"fusenet", "fusenet", "fusenet", "FuseNet", false, true, false},
    };
    ASSERT_EQ(known_architectures().size(), std::size(rows)) << "a new architecture needs its row here";
    for (const Row& r : rows) {
        SCOPED_TRACE(r.architecture);
        const ModelInfo info = architecture_info(r.architecture);
        EXPECT_EQ(info.architecture, r.architecture);
        EXPECT_EQ(info.short_name, r.short_name);
        EXPECT_EQ(info.family, r.family);
        EXPECT_EQ(info.paper_name, r.paper_name);
        EXPECT_EQ(info.fp16_storage, r.fp16);
        EXPECT_EQ(info.sparse_depth_by_default, r.sparse_by_default);
        EXPECT_EQ(info.kitti_sne_masks_up, r.kitti_mask);
    }
}

// A checkpoint one entry short, that entry the one its architecture is recognised by, names the
// closest architecture and the missing entry; a file of some other network names none. Names and
// shapes only, as the EntryCheck pass sees a file (no weights are made: this runs under ASan too).
TEST(TorchCheckpoint, OneEntryShortNamesTheClosestArchitecture) {
    const auto shapes_only = [](const EntryList& entries) {
        StateDict st;
        for (const auto& [name, shape] : entries) st.tensors[name].shape = shape;
        return st;
    };
    const struct {
        EntryList entries;
        const char* entry;
        const char* closest;
    } cases[] = {{expected_entries(net_config_for_variant("b2")), "patch_embed1.proj.weight",
                  "closest: OFF-Net (MiT-b2) (has"},
                 {roadseg::expected_entries(false), "encoder_another_conv1.weight", "closest: SNE-RoadSeg (has"},
                 {fusenet::expected_entries(2), "CBR1_RGB_ENC.0.weight", "closest: FuseNet (has"}};
    for (const auto& c : cases) {
        SCOPED_TRACE(c.closest);
        StateDict st = shapes_only(c.entries);
        if (!st.tensors.erase(c.entry)) {
            ADD_FAILURE() << c.entry << " is no entry of it";
            continue;
        }
        const std::string missing = std::string("missing: ") + c.entry;
        EXPECT_ERROR_MENTIONS(identify_model(st), "matches no known architecture", c.closest, missing.c_str());
    }
    StateDict other;
    other.tensors["encoder.layer1.weight"] = Tensor({4, 4});
    try {
        identify_model(other);
        ADD_FAILURE() << "accepted";
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()).find("closest"), std::string::npos) << e.what();
    }
}

TEST(TorchCheckpoint, DirectoryAndUnknownFormatAreNamed) {
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures), "is a directory");
    const std::string path = temp_path("text.pth");
    write_bytes(path, "this is not a checkpoint at all");
    EXPECT_ERROR_MENTIONS(load_checkpoint(path), "text.pth", "not a checkpoint");
    std::remove(path.c_str());
}

TEST(TorchCheckpoint, SurvivesCyclicAndDeeplyNestedPickles) {
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "cyclic.pth"), "entry 'x' is a list, not a tensor");
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "deep.pth"), "entry 'x' is a list, not a tensor");
}

// ---- legacy (non-zip) torch.save reader --------------------------------------------------------

// expect_same, and the float bits too (== would let -0.0 pass for 0.0).
void expect_bitwise_same(const StateDict& a, const StateDict& b) {
    expect_same(a, b);
    for (const auto& [name, t] : a.tensors) {
        auto it = b.tensors.find(name);
        if (it == b.tensors.end() || it->second.data.size() != t.data.size()) continue;  // reported above
        if (t.data.empty()) continue;  // memcmp must not see the null data() of an empty vector
        EXPECT_EQ(std::memcmp(t.data.data(), it->second.data.data(), t.data.size() * sizeof(float)), 0) << name;
    }
}

TEST(LegacyCheckpoint, ReadsTheSameEntriesAsTheZip) {
    const StateDict zip = load_checkpoint(kFixtures + "good.pth");
    ASSERT_EQ(zip.size(), 81u);
    expect_bitwise_same(load_checkpoint(kFixtures + "legacy_good.pth"), zip);
    expect_bitwise_same(load_torch_checkpoint(kFixtures + "legacy_good.pth"), zip);
    expect_bitwise_same(load_checkpoint(kFixtures + "legacy_wrapped.pth"), zip);    // {"state_dict": {"module.*"}}
    expect_bitwise_same(load_checkpoint(kFixtures + "legacy_protocol4.pth"), zip);  // pickle_protocol=4: FRAMEs
    expect_bitwise_same(load_checkpoint(kFixtures + "legacy_good.pth"),
                        load_safetensors(kFixtures + "good_expected.safetensors"));
    const StateDict small = load_checkpoint(kFixtures + "legacy_small.pth");  // the base of the damaged files
    EXPECT_EQ(small.size(), 9u);
    for (const auto& [name, t] : small.tensors) EXPECT_EQ(t.data, zip.tensors.at(name).data) << name;
}

TEST(LegacyCheckpoint, SniffsTheFormatFromTheFirstBytes) {
    auto head = [](const std::string& file) { return read_bytes(kFixtures + file).substr(0, kCheckpointSniffBytes); };
    EXPECT_EQ(sniff_checkpoint_format(head("good.pth")), CheckpointFormat::TorchZip);
    EXPECT_EQ(sniff_checkpoint_format(head("legacy_good.pth")), CheckpointFormat::TorchLegacy);
    EXPECT_EQ(sniff_checkpoint_format(head("legacy_protocol4.pth")), CheckpointFormat::TorchLegacy);
    EXPECT_EQ(sniff_checkpoint_format(head("good_expected.safetensors")), CheckpointFormat::Safetensors);
    EXPECT_EQ(sniff_checkpoint_format(head("legacy_good.pth").substr(0, 13)), CheckpointFormat::Unknown);
    EXPECT_EQ(sniff_checkpoint_format(std::string("\x80\x02\x8a\x0a") + std::string(10, 'x')),
              CheckpointFormat::Unknown);
    EXPECT_EQ(sniff_checkpoint_format(std::string("\x80\x02\x8a\x0a\0\0\0\0{", 9)), CheckpointFormat::Safetensors);

    // A safetensors header whose length has low byte 0x80 starts like a pickle: still safetensors.
    std::string header = "{\"x\":{\"dtype\":\"F32\",\"shape\":[1],\"data_offsets\":[0,4]}}";
    header += std::string(0x180 - header.size(), ' ');
    const std::string path = temp_path("x80.safetensors");
    write_bytes(path, safetensors_file(header, std::string("\0\0\x80\x3f", 4)));
    EXPECT_EQ(load_checkpoint(path).tensors.at("x").data, std::vector<float>{1.0f});
    std::remove(path.c_str());
}

TEST(LegacyCheckpoint, DamagedFilesGiveClearErrors) {
    auto load = [](const char* file) { return load_checkpoint(kFixtures + file); };
    EXPECT_ERROR_MENTIONS(load("legacy_mid_pickle.pth"), "legacy_mid_pickle.pth", "object pickle", "truncated");
    EXPECT_ERROR_MENTIONS(load("legacy_truncated_storage.pth"), "legacy_truncated_storage.pth", "storage '0' needs",
                          "file has 4 left", "truncated");
    EXPECT_ERROR_MENTIONS(load("legacy_short_storage.pth"), "legacy_short_storage.pth", "'w'", "needs 12",
                          "which has 5");
    EXPECT_ERROR_MENTIONS(load("legacy_count_mismatch.pth"), "legacy_count_mismatch.pth",
                          "storage '0' holds 5 elements in the file", "declares 12");
    EXPECT_ERROR_MENTIONS(load("legacy_missing_key.pth"), "legacy_missing_key.pth",
                          "missing from the storage key list");
    EXPECT_ERROR_MENTIONS(load("legacy_extra_key.pth"), "legacy_extra_key.pth", "names storage '99999'", "no tensor");
    EXPECT_ERROR_MENTIONS(load("legacy_trailing.pth"), "legacy_trailing.pth", "8 bytes of trailing data");
    EXPECT_ERROR_MENTIONS(load("legacy_big_endian.pth"), "legacy_big_endian.pth", "big-endian");
    EXPECT_ERROR_MENTIONS(load("legacy_view.pth"), "legacy_view.pth", "storage view", "not supported");
    EXPECT_ERROR_MENTIONS(load("legacy_float64.pth"), "legacy_float64.pth", "'bad.weight'", "float64");
}

TEST(LegacyCheckpoint, RefusesForbiddenGlobalsWithoutRunningThem) {
    EXPECT_ERROR_MENTIONS(load_checkpoint(kFixtures + "legacy_evil_global.pth"), "forbidden global 'os system'",
                          "legacy_evil_global.pth", "not executed");
}

// Every prefix of a good file is a truncated one; every single-byte change gives a value or an
// Error. Neither may crash, hang or allocate beyond the file's size.
TEST(LegacyCheckpoint, EveryTruncationAndByteFlipIsHandled) {
    const std::string good = read_bytes(kFixtures + "legacy_small.pth");
    ASSERT_GT(good.size(), 500u);
    const std::string path = temp_path("cut.pth");
    struct Remove {
        const std::string& path;
        ~Remove() { std::remove(path.c_str()); }
    } remove_at_exit{path};  // also when an ASSERT returns early
    for (size_t n = 0; n < good.size(); ++n) {
        write_bytes(path, good.substr(0, n));
        const std::string msg = error_of([&] { (void)load_checkpoint(path); });
        ASSERT_NE(msg.find(path), std::string::npos) << "cut at " << n << ": " << msg;
        if (n >= 15) {
            ASSERT_NE(msg.find("truncated"), std::string::npos) << "cut at " << n << ": " << msg;
        }
    }
    for (size_t i = 0; i < good.size(); ++i) {
        for (int flip : {0x01, 0x80, 0xff}) {
            std::string bad = good;
            bad[i] = static_cast<char>(bad[i] ^ flip);
            write_bytes(path, bad);
            try {
                (void)load_checkpoint(path);
            } catch (const Error& e) {
                ASSERT_NE(std::string(e.what()).find(path), std::string::npos) << "byte " << i << ": " << e.what();
            }
        }
    }
    write_bytes(path, good + std::string(1, '\0'));
    EXPECT_ERROR_MENTIONS(load_checkpoint(path), "1 bytes of trailing data");
}

// ---- safetensors --------------------------------------------------------------------------------

StateDict small_state() {
    StateDict sd;
    sd.tensors["a.weight"] = random_tensor({2, 3, 4}, 7);
    sd.tensors["a.bias"] = random_tensor({4}, 8);
    sd.tensors["s"] = Tensor(std::vector<int64_t>{}, std::vector<float>{1.5f});
    sd.tensors["empty"] = Tensor(std::vector<int64_t>{0, 3});
    sd.tensors["quote\"name"] = random_tensor({1}, 9);
    sd.int64s["bn.num_batches_tracked"] = {42};
    sd.int64s["v"] = {1, -2, 3, 4};
    sd.int64_shapes["v"] = {2, 2};
    return sd;
}

TEST(Safetensors, RoundTrip) {
    StateDict sd = small_state();
    const std::string path = temp_path("roundtrip.safetensors");
    save_safetensors(path, sd);
    StateDict back = load_checkpoint(path);
    expect_same(sd, back);
    EXPECT_EQ(back.int64_shape("v"), (std::vector<int64_t>{2, 2}));
    EXPECT_TRUE(back.int64_shape("bn.num_batches_tracked").empty());
    std::remove(path.c_str());
}

// The format requires the byte ranges to tile the data: overlaps (two entries reading the same
// bytes), holes and trailing bytes are refused, whatever order the header lists them in.
TEST(Safetensors, OffsetsMustTileTheDataExactly) {
    const std::string path = temp_path("tile.safetensors");
    auto entry = [](const char* name, int begin, int end) {
        return std::string("\"") + name + "\":{\"dtype\":\"F32\",\"shape\":[" + std::to_string((end - begin) / 4) +
               "],\"data_offsets\":[" + std::to_string(begin) + "," + std::to_string(end) + "]}";
    };
    const std::string data(16, '\0');
    write_bytes(path, safetensors_file("{" + entry("b", 8, 16) + "," + entry("a", 0, 8) + "}", data));
    EXPECT_EQ(load_safetensors(path).tensors.size(), 2u);  // listed out of order: fine
    write_bytes(path, safetensors_file("{" + entry("a", 0, 8) + "," + entry("b", 4, 12) + "}", data.substr(0, 12)));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "'b'", "starts at data byte 4", "overlaps");
    write_bytes(path, safetensors_file("{" + entry("a", 0, 4) + "," + entry("b", 8, 16) + "}", data));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "'b'", "hole");
    write_bytes(path, safetensors_file("{" + entry("a", 0, 8) + "}", data));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "cover 8 of the 16", "trailing");
    std::string nan(8, '\0');
    const float values[2] = {1.0f, std::numeric_limits<float>::quiet_NaN()};
    std::memcpy(nan.data(), values, 8);
    write_bytes(path, safetensors_file("{" + entry("a", 0, 8) + "}", nan));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "entry 'a'", "NaN", "[1]");
    // A header of 200000 `0,`: more values than any header of that size holds.
    std::string flood = "{\"x\":[";
    for (int i = 0; i < 200000; ++i) flood += "0,";
    flood += "0]}";
    write_bytes(path, safetensors_file(flood, ""));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "more values");
    // However long the header, the tree stays under 2^20 values (about 100 MB): 1.1M numbers
    // spaced out to 12 bytes each are within the per-byte budget but not within that bound.
    std::string spaced = "{\"x\":[";
    for (int i = 0; i < 1100000; ++i) spaced += "0,         ";
    spaced += "0]}";
    write_bytes(path, safetensors_file(spaced, ""));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "more values", "at most 1048576");
    // Metadata strings are checked, not kept (a header of 300000 loads in little memory); a value
    // that is not a string is named.
    std::string meta = "{\"__metadata__\":{";
    for (int i = 0; i < 300000; ++i) meta += "\"k" + std::to_string(i) + "\":\"v\",";
    meta += "\"last\":\"v\"}}";
    write_bytes(path, safetensors_file(meta, ""));
    EXPECT_TRUE(load_safetensors(path).tensors.empty());
    write_bytes(path, safetensors_file("{\"__metadata__\":{\"a\":\"x\",\"n\":1}}", ""));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "__metadata__ entry \"n\" is a JSON number, expected a string");
    write_bytes(path, safetensors_file("{\"__metadata__\":{\"a\":{\"b\":\"c\"}}}", ""));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "__metadata__ entry \"a\" is an object, expected a string");
    write_bytes(path, safetensors_file("{\"__metadata__\":{\"a\":\"x\",\"a\":\"y\"}}", ""));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "key \"a\" appears twice");
    std::remove(path.c_str());
}

TEST(Safetensors, DamagedFilesGiveClearErrors) {
    const std::string path = temp_path("bad.safetensors");
    save_safetensors(path, small_state());
    const std::string good = read_bytes(path);

    write_bytes(path, good.substr(0, good.size() - 10));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "data_offsets", "truncated");
    write_bytes(path, good.substr(0, 20));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "header length", "exceeds");
    write_bytes(path, "abc");
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "too short");

    const std::string f16 = "{\"h\":{\"dtype\":\"F16\",\"shape\":[2],\"data_offsets\":[0,4]}}";
    write_bytes(path, safetensors_file(f16, "abcd"));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "'h'", "F16");
    const std::string wrong_size = "{\"x\":{\"dtype\":\"F32\",\"shape\":[3],\"data_offsets\":[0,8]}}";
    write_bytes(path, safetensors_file(wrong_size, "abcdefgh"));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "'x'", "needs 12");
    write_bytes(path, safetensors_file("{\"x\":{\"dtype\":\"F32\",", ""));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "bad JSON");
    const std::string deep = std::string(200, '[') + std::string(200, ']');
    write_bytes(path, safetensors_file(deep, ""));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "nested too deeply");
    const std::string no_offsets = "{\"y\":{\"dtype\":\"I64\",\"shape\":[]}}";
    write_bytes(path, safetensors_file(no_offsets, ""));
    EXPECT_ERROR_MENTIONS(load_safetensors(path), "'y'", "data_offsets");
    std::remove(path.c_str());
}

// ---- OFF-Net entry list and config --------------------------------------------------------------

struct SpecEntry {
    std::string name, dtype;
    std::vector<int64_t> shape;
};

std::vector<SpecEntry> read_spec(const std::string& variant) {
    const std::string path = kSpec + "state_dict_mit_" + variant + ".txt";
    std::ifstream f(path);
    EXPECT_TRUE(f.good()) << path;
    std::vector<SpecEntry> out;
    std::string line;
    while (std::getline(f, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream ls(line);
        SpecEntry e;
        std::string shape;
        ls >> e.name >> e.dtype >> shape;
        if (shape != "scalar") {
            std::istringstream ss(shape);
            std::string d;
            while (std::getline(ss, d, 'x')) e.shape.push_back(std::stoll(d));
        }
        out.push_back(e);
    }
    return out;
}

// A StateDict with the spec's names and shapes; the values are never read, so none are allocated.
StateDict shape_only_state(const std::vector<SpecEntry>& spec) {
    StateDict sd;
    for (const auto& e : spec) {
        if (e.dtype == "int64") {
            sd.int64s[e.name] = std::vector<int64_t>(static_cast<size_t>(shape_numel(e.shape)), 0);
            sd.int64_shapes[e.name] = e.shape;
        } else {
            Tensor t;
            t.shape = e.shape;
            sd.tensors[e.name] = std::move(t);
        }
    }
    return sd;
}

const char* const kVariantNames[] = {"b1", "b2", "b3", "b4", "b5"};

TEST(NetConfig, ExpectedEntriesReproduceTheSpecLists) {
    for (const char* v : kVariantNames) {
        std::vector<SpecEntry> spec = read_spec(v);
        EntryList got = expected_entries(net_config_for_variant(v));
        ASSERT_EQ(got.size(), spec.size()) << v;
        for (size_t i = 0; i < spec.size(); ++i) {
            EXPECT_EQ(got[i].first, spec[i].name) << v << " line " << i;
            EXPECT_EQ(got[i].second, spec[i].shape) << v << " " << spec[i].name;
            EXPECT_EQ(is_int64_entry(spec[i].name) ? "int64" : "float32", spec[i].dtype) << spec[i].name;
        }
    }
}

TEST(NetConfig, DerivesTheVariantFromBlockCounts) {
    for (const char* v : kVariantNames) {
        StateDict sd = shape_only_state(read_spec(v));
        NetConfig c = derive_net_config(sd);
        EXPECT_EQ(c.variant, v);
        EXPECT_EQ(c.depths, net_config_for_variant(v).depths);
        EXPECT_NO_THROW(validate_state_dict(sd, c)) << v;
    }
    EXPECT_EQ(net_config_for_variant("mit_b2").variant, "b2");
    EXPECT_ERROR_MENTIONS(net_config_for_variant("b0"), "'b0'");
    StateDict b2 = shape_only_state(read_spec("b2"));
    b2.tensors["block3.6.norm1.weight"] = Tensor();
    EXPECT_ERROR_MENTIONS(derive_net_config(b2), "[3, 4, 7, 3]");
}

// The paper's ablation variants (spec section 7) are b2's entries less what the variant drops: the
// stages past N and their head projections (the fusion conv then takes N x 256 channels), or
// cam.fc; RGB + depth adds the depth stream's patch embedding after patch_embed4. Each is read
// back off its entries, and a b2 checkpoint is none of them.
TEST(NetConfig, AblationVariantsAreB2LessWhatTheyDrop) {
    const EntryList b2 = expected_entries(net_config_for_variant("b2"));
    const auto dropped_by = [](const std::string& v, const std::string& name) {
        if (v == "b2-sum") return name.rfind("cam.", 0) == 0;
        if (v == "b2-depth") return false;
        const int stages = v.back() - '0';
        for (int s = stages + 1; s <= 4; ++s) {
            const std::string k = std::to_string(s);
            for (const std::string& p :
                 {"patch_embed" + k + ".", "block" + k + ".", "norm" + k + ".", "head.linear_c" + k + "."})
                if (name.rfind(p, 0) == 0) return true;
        }
        return false;
    };
    ASSERT_EQ(ablation_variants(), (std::vector<std::string>{"b2-s1", "b2-s2", "b2-s3", "b2-sum", "b2-depth"}));
    for (const std::string& v : ablation_variants()) {
        SCOPED_TRACE(v);
        const NetConfig c = net_config_for_variant(v);
        EXPECT_EQ(c.id(), v);
        EntryList want;
        for (auto [name, shape] : b2) {
            if (dropped_by(v, name)) continue;
            if (name == "head.linear_fuse.conv.weight") shape[1] = int64_t(c.stages) * 256;
            want.emplace_back(name, shape);
            if (v == "b2-depth" && name == "patch_embed4.norm.bias")
                for (auto entry : EntryList{{"patch_embed1_depth.proj.weight", {64, 1, 7, 7}},
                                            {"patch_embed1_depth.proj.bias", {64}},
                                            {"patch_embed1_depth.norm.weight", {64}},
                                            {"patch_embed1_depth.norm.bias", {64}}})
                    want.push_back(entry);
        }
        EXPECT_EQ(expected_entries(c), want);
        StateDict sd;
        for (const auto& [name, shape] : want) sd.tensors[name].shape = shape;
        const NetConfig read = derive_net_config(sd);
        EXPECT_EQ(read.id(), v);
        EXPECT_EQ(read.stages, c.stages);
        EXPECT_EQ(read.cross_attention, c.cross_attention);
        EXPECT_EQ(read.depth_stream, c.depth_stream);
        EXPECT_NO_THROW(validate_state_dict(sd, read));
        // A b2 checkpoint validated as the variant is refused with the entries it should not have,
        // or lacks.
        StateDict full;
        for (const auto& [name, shape] : b2) full.tensors[name].shape = shape;
        if (c.depth_stream)
            EXPECT_ERROR_MENTIONS(validate_state_dict(full, c), "missing entry 'patch_embed1_depth.proj.weight'");
        else if (c.stages == 4)
            EXPECT_ERROR_MENTIONS(validate_state_dict(full, c), "unexpected entry 'cam.fc.weight'");
    }
    StateDict b2_state;
    for (const auto& [name, shape] : b2) b2_state.tensors[name].shape = shape;
    EXPECT_EQ(derive_net_config(b2_state).id(), "b2");
    EXPECT_ERROR_MENTIONS(net_config_for_variant("b2-s4"), "'b2-s4'", "-sum");
    EXPECT_ERROR_MENTIONS(net_config_for_variant("b2-"), "'b2-'");
    // Blocks in stages 1 and 3 but not 2: no variant.
    StateDict gap = b2_state;
    for (auto it = gap.tensors.begin(); it != gap.tensors.end();)
        it = it->first.rfind("block2.", 0) == 0 ? gap.tensors.erase(it) : std::next(it);
    EXPECT_ERROR_MENTIONS(derive_net_config(gap), "[3, 0, 6, 3]");
}

TEST(NetConfig, ParameterCountOfB2IsThePapers) {
    StateDict sd = shape_only_state(read_spec("b2"));
    EXPECT_EQ(count_parameters(sd), 25209608);
    EXPECT_EQ(count_entry_elements(sd), 25210121);
}

TEST(NetConfig, ValidateNamesMissingWrongAndUnexpectedEntries) {
    const NetConfig c = net_config_for_variant("b1");
    StateDict base = shape_only_state(read_spec("b1"));

    StateDict missing = base;
    missing.tensors.erase("block2.1.attn.kv.bias");
    EXPECT_ERROR_MENTIONS(validate_state_dict(missing, c), "missing entry 'block2.1.attn.kv.bias'", "256", "MiT-b1");

    StateDict wrong = base;
    wrong.tensors["head.linear_c3.proj.weight"].shape = {256, 321};
    EXPECT_ERROR_MENTIONS(validate_state_dict(wrong, c), "'head.linear_c3.proj.weight'", "256x321", "256x320");

    StateDict extra = base;
    extra.tensors["decoder.extra.weight"].shape = {3};
    EXPECT_ERROR_MENTIONS(validate_state_dict(extra, c), "unexpected entry 'decoder.extra.weight'");

    StateDict as_int = base;
    as_int.tensors.erase("cam.fc.bias");
    as_int.int64s["cam.fc.bias"] = std::vector<int64_t>(64, 0);
    EXPECT_ERROR_MENTIONS(validate_state_dict(as_int, c), "'cam.fc.bias' is int64");

    // Unused entries may be absent (or carry other shapes): they are ignored, but only under the
    // names the architecture defines.
    StateDict pruned = base;
    for (auto it = pruned.tensors.begin(); it != pruned.tensors.end();)
        it = is_ignored_entry(it->first) ? pruned.tensors.erase(it) : std::next(it);
    pruned.int64s.clear();
    EXPECT_NO_THROW(validate_state_dict(pruned, c));
    pruned.tensors["pam_1.alpha"].shape = {5};
    EXPECT_NO_THROW(validate_state_dict(pruned, c));
    StateDict unknown = pruned;
    unknown.tensors["pam_9.whatever"].shape = {5};
    EXPECT_ERROR_MENTIONS(validate_state_dict(unknown, c), "unexpected entry 'pam_9.whatever'");
    unknown = pruned;
    unknown.int64s["x.num_batches_tracked"] = {1};
    EXPECT_ERROR_MENTIONS(validate_state_dict(unknown, c), "unexpected entry 'x.num_batches_tracked'");
}

// ---- a full-size random b1 checkpoint, generated at test time --------------------------------------

const char* const kPython = OFFNET_PYTHON;

bool python_with_torch() {
    static const bool ok =
        std::system((std::string(kPython) + " -c 'import torch, numpy' >/dev/null 2>&1").c_str()) == 0;
    return ok;
}

// Runs scripts/golden/make_net_golden.py into a fresh temporary folder; returns it ("" on failure).
std::string make_golden(const std::string& extra_args) {
    std::string dir = temp_path("golden_XXXXXX");
    if (!mkdtemp(dir.data())) return "";
    const std::string cmd = std::string(kPython) + " " + kSource +
                            "/scripts/golden/make_net_golden.py --variant b1 --height 64 " +
                            "--width 96 --seed 0 --out " + dir + " " + extra_args + " >/dev/null";
    return std::system(cmd.c_str()) == 0 ? dir : "";
}

void remove_tree(const std::string& dir) {
    if (!dir.empty()) (void)std::system(("rm -rf '" + dir + "'").c_str());
}

TEST(GoldenCheckpoint, RandomB1LoadsValidatesAndMatchesItsSafetensorsCopy) {
    if (!python_with_torch()) OFFNET_GOLDEN_SKIP() << kPython << " with torch is not available";
    const std::string dir = make_golden("--safetensors");
    ASSERT_FALSE(dir.empty()) << "make_net_golden.py failed";
    StateDict sd = load_checkpoint(dir + "/weights.pth");
    expect_same(sd, load_checkpoint(dir + "/weights.safetensors"));
    NetConfig c = derive_net_config(sd);
    EXPECT_EQ(c.variant, "b1");
    EXPECT_NO_THROW(validate_state_dict(sd, c));
    EXPECT_EQ(count_parameters(sd), 14164744);  // sum(p.numel() for p in model.parameters())
    EXPECT_EQ(sd.int64s.at("head.linear_fuse.bn.num_batches_tracked"), std::vector<int64_t>{1000});
    EXPECT_EQ(load_npy(dir + "/rgb.npy").shape, (std::vector<int64_t>{1, 3, 64, 96}));
    EXPECT_EQ(load_npy(dir + "/logits.npy").shape, (std::vector<int64_t>{1, 2, 16, 24}));
    remove_tree(dir);
}

TEST(GoldenCheckpoint, DamagedFullCheckpointsGiveClearErrors) {
    if (!python_with_torch()) OFFNET_GOLDEN_SKIP() << kPython << " with torch is not available";
    const std::string missing = make_golden("--damage missing");
    ASSERT_FALSE(missing.empty());
    StateDict sd = load_checkpoint(missing + "/weights.pth");
    EXPECT_ERROR_MENTIONS(validate_state_dict(sd, derive_net_config(sd)), "missing entry 'block1.0.attn.q.weight'",
                          "64x64");
    remove_tree(missing);

    const std::string f64 = make_golden("--damage float64");
    ASSERT_FALSE(f64.empty());
    EXPECT_ERROR_MENTIONS(load_checkpoint(f64 + "/weights.pth"), "'cam.fc.weight'", "float64");
    remove_tree(f64);
}

// The full b1 checkpoint re-saved by torch in the legacy format: the same StateDict, and
// `offnet convert` writes the same safetensors bytes from either file.
TEST(GoldenCheckpoint, LegacyB1ConvertsLikeTheZip) {
    if (!python_with_torch()) OFFNET_GOLDEN_SKIP() << kPython << " with torch is not available";
    const std::string dir = make_golden("");
    ASSERT_FALSE(dir.empty()) << "make_net_golden.py failed";
    const std::string zip = dir + "/weights.pth", legacy = dir + "/legacy.pth";
    const std::string resave = std::string(kPython) +
                               " -c 'import sys, torch; torch.save(torch.load(sys.argv[1]), sys.argv[2], "
                               "_use_new_zipfile_serialization=False)' " +
                               zip + " " + legacy;
    ASSERT_EQ(std::system(resave.c_str()), 0) << resave;
    ASSERT_EQ(sniff_checkpoint_format(read_bytes(legacy).substr(0, kCheckpointSniffBytes)),
              CheckpointFormat::TorchLegacy);
    expect_bitwise_same(load_checkpoint(legacy), load_checkpoint(zip));

    for (const std::string& in : {zip, legacy}) {
        const std::string cmd = std::string(OFFNET_CLI) + " convert " + in + " " + in + ".safetensors >/dev/null";
        ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    }
    const std::string from_zip = read_bytes(zip + ".safetensors");
    EXPECT_GT(from_zip.size(), size_t(14164744) * 4);
    EXPECT_TRUE(from_zip == read_bytes(legacy + ".safetensors")) << "the two conversions differ";
    remove_tree(dir);
}

// The golden folders' key (tests/support/golden.hpp) follows the make script and every scripts/
// module it imports, however imported, so that editing a torch model script makes its data anew.
TEST(GoldenCheckpoint, ScriptKeyFollowsEveryImportedModule) {
    std::string dir = temp_path("scripts_XXXXXX");
    ASSERT_NE(mkdtemp(dir.data()), nullptr);
    const auto write = [&dir](const std::string& name, const std::string& text) {
        std::ofstream(dir + "/" + name) << text;
    };
    write("make_x.py", "import os\nfrom model_x import build  # noqa\n");
    write("model_x.py", "import common_x, numpy\n");
    write("common_x.py", "A = 1\n");
    write("unrelated.py", "B = 1\n");
    const std::string before = offnet::test::script_key("make_x.py", dir);
    EXPECT_EQ(before.size(), 12u);
    EXPECT_EQ(offnet::test::script_key("make_x.py", dir), before) << "the key is not a function of the files";
    write("unrelated.py", "B = 2\n");
    EXPECT_EQ(offnet::test::script_key("make_x.py", dir), before) << "a module not imported changed the key";
    write("common_x.py", "A = 2\n");  // imported by an imported module, in an "import a, b" line
    const std::string edited = offnet::test::script_key("make_x.py", dir);
    EXPECT_NE(edited, before) << "an edit two imports away kept the key";
    write("model_x.py", "import common_x, numpy\n# edited\n");
    EXPECT_NE(offnet::test::script_key("make_x.py", dir), edited) << "an edit of a from-imported module kept the key";
    // A module in a sibling folder of scripts/ (golden/ imports torch_models/) counts too.
    std::filesystem::create_directories(dir + "/golden");
    std::filesystem::create_directories(dir + "/models");
    write("models/net_x.py", "C = 1\n");
    write("golden/make_y.py", "from net_x import C  # noqa\n");
    const std::string y = offnet::test::script_key("golden/make_y.py", dir);
    write("models/net_x.py", "C = 2\n");
    EXPECT_NE(offnet::test::script_key("golden/make_y.py", dir), y)
        << "an edit of a module in another folder kept the key";
    EXPECT_NE(offnet::test::script_key("golden/make_net_golden.py"),
              offnet::test::script_key("golden/make_fusenet_golden.py"));
    remove_tree(dir);
}

}  // namespace
