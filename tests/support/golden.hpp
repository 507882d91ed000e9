// Golden data made at test time by the repo's PyTorch scripts (Debian's python3-torch).
#pragma once
#include <string>

namespace offnet::test {

// Every golden folder's name ends in "_<key>", script_key() of the script that makes it: an edited
// script (or a module it imports) makes its data anew instead of reusing what the old one wrote.
//
// Runs scripts/golden/make_net_golden.py into build/golden/<variant>_<w>x<h>_s<seed>_<key>/ (with
// "_logits" before the key when `stages` is false, so that neither form is taken for the other;
// reused when it is already complete) and returns that folder. Fails the test when the script fails.
std::string net_golden(const std::string& variant, int width, int height, int seed, bool stages = true);
// Runs scripts/golden/make_sne_roadseg_golden.py (variant "sne" or "depth") into
// build/golden/roadseg_<variant>_s<seed>_<key>/ for the sizes "WxH,WxH" (weights shared by the sizes,
// in zip and legacy torch formats; each size reused when complete) and returns that folder.
std::string roadseg_golden(const std::string& variant, int seed, const std::string& sizes, bool features = true);
// The same for FuseNet (scripts/golden/make_fusenet_golden.py, 2 labels): build/golden/fusenet_s<seed>_<key>/.
std::string fusenet_golden(int seed, const std::string& sizes, bool features = true);
bool python_torch_available();
// 12 hex digits of a hash of `scripts_dir`/`script` (a path under it, e.g.
// "golden/make_net_golden.py") and of the scripts it imports, transitively: from its own folder
// or any other folder of `scripts_dir`.
std::string script_key(const std::string& script, const std::string& scripts_dir = OFFNET_SOURCE_DIR "/scripts");
// Makes the folder `dir` once for every test process: ctest -j runs each test of a binary as its own
// process, and tests that share made-once data (a golden, a synthetic dataset) once made it at the
// same time and read each other's half-written files (CI's run of 0a949e6, 2026-12-17: "rgb.npy:
// not a .npy file").
// Holds an exclusive flock on `dir`.lock while it checks `dir`/complete and, when that is missing,
// empties `dir`, runs `command` (which writes into it) and writes `dir`/complete if it exited 0.
// Returns whether `dir` is complete.
bool make_folder_once(const std::string& dir, const std::string& command);
// The lock make_folder_once() holds, for makers with their own completeness test: an exclusive
// flock on `path`.lock (its folder is created), released when this goes out of scope.
class FolderLock {
public:
    explicit FolderLock(const std::string& path);
    ~FolderLock();
    FolderLock(const FolderLock&) = delete;
    FolderLock& operator=(const FolderLock&) = delete;

private:
    int fd_ = -1;
};
// Runs a shell command, returns its exit status.
int run_command(const std::string& cmd);

}  // namespace offnet::test
