#include "support/golden.hpp"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>

namespace offnet::test {

namespace {

// Where `import module` in scripts/`importer` finds module.py, as the golden scripts' sys.path
// does: the importer's own folder, then each folder of scripts/ (golden/, torch_models/, ...).
// The path relative to `root`, or "" for a module that is not a script (numpy, torch).
std::string find_script_module(const std::string& root, const std::string& importer, const std::string& module) {
    namespace fs = std::filesystem;
    const fs::path own = fs::path(importer).parent_path() / (module + ".py");
    if (fs::exists(fs::path(root) / own)) return own.string();
    std::set<std::string> folders;  // sorted: the same answer whatever the directory order
    for (const fs::directory_entry& e : fs::directory_iterator(root))
        if (e.is_directory()) folders.insert(e.path().filename().string());
    for (const std::string& folder : folders)
        if (fs::exists(fs::path(root) / folder / (module + ".py"))) return folder + "/" + module + ".py";
    return "";
}

// The scripts that `script` (a path under `root`) imports ("import x" or "from x import ..."
// lines naming a script), transitively, `script` included; sorted, so the order of imports does
// not matter.
void collect_script_sources(const std::string& root, const std::string& script, std::set<std::string>& seen) {
    if (!seen.insert(script).second) return;
    std::ifstream in(root + "/" + script);
    if (!in) throw std::runtime_error(root + "/" + script + ": cannot read the golden script");
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream words(line);
        std::string keyword, module;
        words >> keyword >> module;
        if (keyword != "import" && keyword != "from") continue;
        module = module.substr(0, module.find_first_of(",."));
        const std::string file = find_script_module(root, script, module);
        if (!file.empty()) collect_script_sources(root, file, seen);
    }
}

}  // namespace

std::string script_key(const std::string& script, const std::string& scripts_dir) {
    std::set<std::string> sources;
    collect_script_sources(scripts_dir, script, sources);
    // FNV-1a (64-bit) over each file's name and bytes: a content key, not a security hash.
    uint64_t hash = 14695981039346656037ull;
    const auto mix = [&hash](const std::string& bytes) {
        for (const unsigned char c : bytes) hash = (hash ^ c) * 1099511628211ull;
    };
    for (const std::string& source : sources) {
        std::ifstream in(scripts_dir + "/" + source, std::ios::binary);
        std::ostringstream bytes;
        bytes << in.rdbuf();
        mix(source);
        mix(bytes.str());
    }
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
    return std::string(hex, 12);
}

int run_command(const std::string& cmd) {
    int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : 128;
}

bool python_torch_available() {
    static int ok = run_command(std::string(OFFNET_PYTHON) + " -c 'import torch' >/dev/null 2>&1") == 0 ? 1 : 0;
    return ok == 1;
}

FolderLock::FolderLock(const std::string& path) {
    const std::string lock = path + ".lock";
    std::filesystem::create_directories(std::filesystem::path(lock).parent_path());
    fd_ = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw std::runtime_error(lock + ": cannot open the lock file: " + std::strerror(errno));
    while (::flock(fd_, LOCK_EX) != 0) {
        if (errno == EINTR) continue;
        const int err = errno;
        ::close(fd_);
        throw std::runtime_error(lock + ": cannot lock: " + std::strerror(err));
    }
}

FolderLock::~FolderLock() { ::close(fd_); }  // closing the descriptor releases the flock

bool make_folder_once(const std::string& dir, const std::string& command) {
    namespace fs = std::filesystem;
    const FolderLock lock(dir);
    if (fs::exists(dir + "/complete")) return true;
    fs::remove_all(dir);  // a half-made folder from a run that was killed
    fs::create_directories(dir);
    if (run_command(command) != 0) return false;
    return std::ofstream(dir + "/complete").good();
}

std::string net_golden(const std::string& variant, int width, int height, int seed, bool stages) {
    const std::string dir = std::string(OFFNET_BINARY_DIR) + "/golden/" + variant + "_" + std::to_string(width) + "x" +
                            std::to_string(height) + "_s" + std::to_string(seed) +
                            (stages ? "" : "_logits") +  // a folder without stages is not one with them
                            "_" + script_key("golden/make_net_golden.py");
    const std::string cmd =
        std::string(OFFNET_PYTHON) + " " + OFFNET_SOURCE_DIR + "/scripts/golden/make_net_golden.py --variant " +
        variant + " --width " + std::to_string(width) + " --height " + std::to_string(height) + " --seed " +
        std::to_string(seed) + " --out " + dir + (stages ? " --stages" : "") + " > " + dir + "/log.txt 2>&1";
    EXPECT_TRUE(make_folder_once(dir, cmd)) << "golden script failed: " << cmd << " (see " << dir << "/log.txt)";
    return dir;
}

namespace {

// Runs scripts/`script` (make_sne_roadseg_golden.py's layout) into `dir` unless every size is complete.
std::string model_golden(const std::string& script, const std::string& dir, const std::string& extra, int seed,
                         const std::string& sizes, bool features) {
    namespace fs = std::filesystem;
    const FolderLock lock(dir);  // the tests of one model share `dir` (see make_folder_once)
    bool complete = fs::exists(dir + "/weights_legacy.pth");
    for (size_t b = 0; complete && b < sizes.size();) {
        const size_t e = std::min(sizes.find(',', b), sizes.size());
        complete = fs::exists(dir + "/" + sizes.substr(b, e - b) + "/complete");
        b = e + 1;
    }
    if (complete) return dir;
    fs::create_directories(dir);
    const std::string cmd = std::string(OFFNET_PYTHON) + " " + OFFNET_SOURCE_DIR + "/scripts/" + script + " --legacy " +
                            extra + " --seed " + std::to_string(seed) + " --sizes " + sizes + " --out " + dir +
                            (features ? " --features" : "") + " >> " + dir + "/log.txt 2>&1";
    EXPECT_EQ(run_command(cmd), 0) << "golden script failed: " << cmd << " (see " << dir << "/log.txt)";
    return dir;
}

}  // namespace

std::string roadseg_golden(const std::string& variant, int seed, const std::string& sizes, bool features) {
    const std::string dir = std::string(OFFNET_BINARY_DIR) + "/golden/roadseg_" + variant + "_s" +
                            std::to_string(seed) + "_" + script_key("golden/make_sne_roadseg_golden.py");
    return model_golden("golden/make_sne_roadseg_golden.py", dir, "--variant " + variant, seed, sizes, features);
}

std::string fusenet_golden(int seed, const std::string& sizes, bool features) {
    const std::string dir = std::string(OFFNET_BINARY_DIR) + "/golden/fusenet_s" + std::to_string(seed) + "_" +
                            script_key("golden/make_fusenet_golden.py");
    return model_golden("golden/make_fusenet_golden.py", dir, "--labels 2", seed, sizes, features);
}

}  // namespace offnet::test
