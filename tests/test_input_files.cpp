// Input files read strictly and outputs written atomically (issue 13): the .npy reader against
// every header field, directories and missing files told apart, duplicate calib keys, outputs to
// a full device or a missing folder, image formats that cannot hold the data, the interrupt flag.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "offnet/error.hpp"
#include "offnet/file_io.hpp"
#include "offnet/sensor_io.hpp"
#include "offnet/tensor.hpp"

namespace {

using namespace offnet;

std::string scratch(const std::string& name) {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir ? dir : "/tmp") + "/offnet_test_input_" + std::to_string(::getpid()) + "_" + name;
}

void write_bytes(const std::string& path, const std::string& bytes) {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string error_of(const std::function<void()>& fn) {
    try {
        fn();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

void expect_error(const std::function<void()>& fn, std::initializer_list<std::string> needles) {
    const std::string msg = error_of(fn);
    ASSERT_FALSE(msg.empty()) << "no offnet::Error thrown";
    for (const auto& n : needles)
        EXPECT_NE(msg.find(n), std::string::npos) << "message '" << msg << "' lacks '" << n << "'";
}

// A .npy file as numpy writes it (version 1.0, header padded to 64 bytes), with hooks to damage it.
std::string npy(const std::string& dict, const std::string& data, int major = 1, int pad_to = 64, int len_delta = 0) {
    std::string header = dict;
    const size_t prefix = major == 1 ? 10 : 12;
    header.append((pad_to - (prefix + header.size() + 1) % pad_to) % pad_to, ' ');
    header += '\n';
    std::string out = std::string("\x93NUMPY", 6) + static_cast<char>(major) + '\0';
    const uint32_t len = static_cast<uint32_t>(static_cast<int>(header.size()) + len_delta);
    for (size_t i = 0; i < prefix - 8; ++i) out += static_cast<char>((len >> (8 * i)) & 0xff);
    return out + header + data;
}

std::string floats(std::initializer_list<float> v) {
    return std::string(reinterpret_cast<const char*>(v.begin()), v.size() * 4);
}

const std::string kDict23 = "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }";

TEST(NpyReader, ReadsWhatNumpyWrites) {
    const std::string path = scratch("ok.npy");
    write_bytes(path, npy(kDict23, floats({1, 2, 3, 4, 5, 6})));
    Tensor t = load_npy(path);
    EXPECT_EQ(t.shape, (std::vector<int64_t>{2, 3}));
    EXPECT_EQ(t.data[5], 6.0f);
    // Version 2.0 (u32 length), keys in another order, 16-byte padding (numpy < 1.14), a 1-tuple.
    write_bytes(path, npy("{'shape': (3,), 'fortran_order': False, 'descr': '<f4'}", floats({1, 2, 3}), 2, 16));
    EXPECT_EQ(load_npy(path).shape, (std::vector<int64_t>{3}));
    // A header aligned to nothing (the data at byte 70 here): numpy.load reads it (numpy 1.24), so
    // the tool does too.
    write_bytes(path, npy("{'shape': (3,), 'fortran_order': False, 'descr': '<f4'}", floats({1, 2, 3}), 2, 1));
    EXPECT_EQ(load_npy(path).data, (std::vector<float>{1, 2, 3}));
    save_npy(path, t);  // and our own writer round-trips
    EXPECT_EQ(load_npy(path).data, t.data);
    std::remove(path.c_str());
}

TEST(NpyReader, RefusesEveryMalformedField) {
    const std::string path = scratch("bad.npy");
    const std::string six = floats({1, 2, 3, 4, 5, 6});
    auto refuses = [&](const std::string& bytes, std::initializer_list<std::string> needles) {
        write_bytes(path, bytes);
        expect_error([&] { load_npy(path); }, needles);
    };
    refuses(npy(kDict23, six, 9), {"version 9.0"});
    refuses(npy(kDict23, six, 1, 64, -20), {"must end with spaces and one newline"});  // header length 20 short
    refuses(npy(kDict23, six, 1, 64, +4), {".npy"});                                   // 4 bytes long
    refuses(npy(kDict23, six + "xx"), {"trailing bytes"});
    refuses(npy(kDict23, six.substr(0, 20)), {"truncated"});
    refuses(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (64abc, 3), }", six), {"expected ',' or ')'"});
    refuses(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (-2, 3), }", six), {"not a non-negative integer"});
    refuses(npy("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }", six), {"'<f8'"});
    refuses(npy("{'descr': '<f4', 'fortran_order': True, 'shape': (2, 3), }", six), {"Fortran"});
    refuses(npy("{'descr': '<f4', 'shape': (2, 3), }", six), {"no 'fortran_order'"});
    refuses(npy("{'descr': '<f4', 'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }", six), {"twice"});
    refuses(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), 'x': 1}", six), {"unknown key 'x'"});
    // 2^62 x 2^62 overflows int64 (it crashed once); 192 bytes must not allocate 3 GB either.
    refuses(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (1, 3, 4611686018427387904, 4611686018427387904), }",
                six),
            {"more than"});
    refuses(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (800000000,), }", six),
            {"needs exactly 3200000000"});
    refuses("\x93NUMPX", {"bad magic"});
    std::remove(path.c_str());
}

TEST(InputFiles, MissingFileAndDirectoryAreToldApart) {
    expect_error([] { load_npy("/nonexistent/x.npy"); }, {"/nonexistent/x.npy", "no such file"});
    expect_error([] { load_npy("/tmp"); }, {"/tmp", "is a directory"});
    expect_error([] { read_lidar_bin("/tmp", 4); }, {"LiDAR scan /tmp", "is a directory"});
    expect_error([] { read_orfd_calib("/tmp"); }, {"calib file /tmp", "is a directory"});
    expect_error([] { read_rgb("/tmp"); }, {"RGB image /tmp", "is a directory"});
}

TEST(InputFiles, DuplicateCalibKeyIsAnError) {
    const std::string path = scratch("dup_calib.txt");
    const std::string k = "cam_K: 1 0 0 0 1 0 0 0 1\n";
    write_bytes(path, k + "cam_RT: 1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1\nlidar_R: 1 0 0 0 1 0 0 0 1\nlidar_T: 0 0 0\n" + k);
    expect_error([&] { read_orfd_calib(path); }, {path, "'cam_K' appears twice"});
    std::remove(path.c_str());
}

TEST(InputFiles, NonFiniteValuesAreNamedWithTheirIndex) {
    Tensor t({1, 2, 3}, 0.5f);
    EXPECT_NO_THROW(require_finite(t, "x"));
    t.data[4] = std::numeric_limits<float>::infinity();
    expect_error([&] { require_finite(t, "input 'rgb'"); }, {"input 'rgb'", "inf", "[0, 1, 1]", "flat 4"});
    t.data[1] = std::numeric_limits<float>::quiet_NaN();
    expect_error([&] { require_finite(t, "x"); }, {"NaN", "[0, 0, 1]"});
}

TEST(OutputFiles, FullDeviceMissingFolderAndFolderTargetFailNamingTheFile) {
    expect_error([] { write_file_atomic("/dev/full", std::string(100000, 'x'), "report JSON"); },
                 {"report JSON /dev/full", "write failed"});
    expect_error([] { write_file_atomic("/nonexistent_dir/x.json", "{}", "report JSON"); },
                 {"/nonexistent_dir/x.json", "does not exist"});
    expect_error([] { write_file_atomic("/tmp", "{}", "report JSON"); }, {"/tmp", "is a directory"});
    try {
        write_file_atomic("/dev/full", "x", "JSON");
        ADD_FAILURE() << "no error";
    } catch (const WriteError&) {
        // a write failure is a WriteError: the frame loops stop on it instead of skipping a frame
    }
    expect_error([] { require_output_location("/nonexistent_dir/x.npy", "--out"); }, {"--out", "does not exist"});
    expect_error([] { require_output_location("/tmp/", "--out"); }, {"--out", "folder"});
}

TEST(OutputFiles, AtomicWriteReplacesWholeAndLeavesNoTemporary) {
    const std::string path = scratch("atomic.txt");
    write_file_atomic(path, "first", "text");
    write_file_atomic(path, std::vector<std::string_view>{"sec", "ond"}, "text");
    std::ifstream f(path);
    std::stringstream ss;
    ss << f.rdbuf();
    EXPECT_EQ(ss.str(), "second");
    const std::string dir = path.substr(0, path.find_last_of('/'));
    const std::string temp =
        dir + "/." + path.substr(path.find_last_of('/') + 1) + ".partial-" + std::to_string(::getpid());
    struct stat st {};
    EXPECT_NE(::stat(temp.c_str(), &st), 0) << "temporary left behind: " << temp;
    std::remove(path.c_str());
}

TEST(OutputFiles, ImageFormatMustHoldTheSamples) {
    EXPECT_NO_THROW(require_image_output("d.png", "--sparse", true));
    EXPECT_NO_THROW(require_image_output("d.JPG", "--overlay", false));
    try {
        require_image_output("s.jpg", "--sparse", true);
        ADD_FAILURE() << "16-bit depth as .jpg accepted";
    } catch (const InvalidArgument& e) {  // a usage error: exit 2
        EXPECT_NE(std::string(e.what()).find("16-bit"), std::string::npos) << e.what();
    }
    expect_error([] { require_image_output("x.gif", "--out", false); }, {"unknown image extension '.gif'"});
    expect_error([] { write_depth_png(scratch("depth.jpg"), Tensor({4, 4}, 1.0f), 256.0f); }, {"16-bit"});
}

// image_size() reads a PNG's IHDR or a JPEG's SOF marker without decoding; another format (BMP)
// is decoded. Each must agree with what OpenCV decodes, and a damaged file is an Error.
TEST(InputFiles, ImageSizeFromTheHeaderAgreesWithTheDecoder) {
    cv::Mat picture(23, 37, CV_8UC3, cv::Scalar(10, 200, 30));
    for (const char* ext : {".png", ".jpg", ".bmp"}) {
        const std::string path = scratch(std::string("size") + ext);
        ASSERT_TRUE(cv::imwrite(path, picture)) << path;
        const cv::Mat decoded = cv::imread(path, cv::IMREAD_UNCHANGED);
        EXPECT_EQ(image_size(path), std::make_pair(decoded.cols, decoded.rows)) << ext;
        std::remove(path.c_str());
    }
    const std::string damaged = scratch("damaged.png");
    write_bytes(damaged, "\x89PNG\r\n\x1a\n not a header");
    expect_error([&] { image_size(damaged); }, {damaged, "cannot decode"});
    std::remove(damaged.c_str());
    expect_error([] { image_size(scratch("missing.png")); }, {"missing.png"});
}

TEST(Interrupts, FirstSignalSetsTheFlagThatFrameLoopsPoll) {
    install_interrupt_handlers();
    EXPECT_EQ(interrupt_signal(), 0);
    EXPECT_NO_THROW(throw_if_interrupted());
    std::raise(SIGTERM);
    EXPECT_EQ(interrupt_signal(), SIGTERM);
    try {
        throw_if_interrupted();
        ADD_FAILURE() << "no Interrupted thrown";
    } catch (const Interrupted& e) {
        EXPECT_EQ(e.signal(), SIGTERM);
        EXPECT_NE(std::string(e.what()).find("SIGTERM"), std::string::npos);
    }
    // (A second signal would _exit(143) after removing temporaries: the CLI tests cover that.)
}

std::atomic<int> g_host_handler_calls{0};
extern "C" void count_host_signal(int) { ++g_host_handler_calls; }

// A host program's own SIGINT handler (Python's) is lent to the engine for the length of a scope:
// inside, a signal sets the engine's flag only; at the end the host's handler is back and sees the
// signal, unless the scope ends by the Interrupted that reports it; nested scopes give the
// handler back once, at the outermost; an ignored signal stays ignored. (Second signals and the grace:
// python/tests/test_signals.py.)
TEST(Interrupts, AScopeLendsTheHostsHandlersAndGivesTheSignalBack) {
    struct sigaction host {
    }, before{};
    host.sa_handler = count_host_signal;
    sigemptyset(&host.sa_mask);
    ASSERT_EQ(::sigaction(SIGINT, &host, &before), 0);
    {
        const InterruptScope scope(60);
        std::raise(SIGINT);
        EXPECT_EQ(interrupt_signal(), SIGINT);
        EXPECT_EQ(g_host_handler_calls.load(), 0);
    }
    EXPECT_EQ(g_host_handler_calls.load(), 1);
    EXPECT_EQ(interrupt_signal(), 0);
    try {
        const InterruptScope scope(60);
        std::raise(SIGINT);
        throw_if_interrupted();
        ADD_FAILURE() << "no Interrupted thrown";
    } catch (const Interrupted& e) {
        EXPECT_EQ(e.signal(), SIGINT);
    }
    EXPECT_EQ(g_host_handler_calls.load(), 1) << "raised again though Interrupted reported it";
    {
        const InterruptScope outer(60);
        { const InterruptScope inner(60); }
        std::raise(SIGINT);
        EXPECT_EQ(g_host_handler_calls.load(), 1) << "the inner scope gave the handler back early";
    }
    EXPECT_EQ(g_host_handler_calls.load(), 2);
    EXPECT_THROW(InterruptScope(0), Error);
    // A signal the host ignores (a worker process's SIGINT) stays ignored inside a scope.
    struct sigaction ignore {};
    ignore.sa_handler = SIG_IGN;
    sigemptyset(&ignore.sa_mask);
    ASSERT_EQ(::sigaction(SIGINT, &ignore, nullptr), 0);
    {
        const InterruptScope scope(60);
        std::raise(SIGINT);
        EXPECT_EQ(interrupt_signal(), 0);
    }
    struct sigaction after {};
    ::sigaction(SIGINT, nullptr, &after);
    EXPECT_EQ(after.sa_handler, SIG_IGN);
    ::sigaction(SIGINT, &before, nullptr);
}

}  // namespace
