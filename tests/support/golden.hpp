// Golden data made at test time by the repo's PyTorch scripts (Debian's python3-torch).
#pragma once
#include <string>

namespace offnet::test {

// Runs scripts/make_net_golden.py into build/golden/<variant>_<w>x<h>_s<seed>/ (reused when it
// is already complete) and returns that folder. Fails the test when the script fails.
std::string net_golden(const std::string& variant, int width, int height, int seed, bool stages = true);
// Runs scripts/make_sne_roadseg_golden.py (variant "sne" or "depth") into
// build/golden/roadseg_<variant>_s<seed>/ for the sizes "WxH,WxH" (weights shared by the sizes,
// in zip and legacy torch formats; each size reused when complete) and returns that folder.
std::string roadseg_golden(const std::string& variant, int seed, const std::string& sizes, bool features = true);
// The same for FuseNet (scripts/make_fusenet_golden.py, 2 labels): build/golden/fusenet_s<seed>/.
std::string fusenet_golden(int seed, const std::string& sizes, bool features = true);
bool python_torch_available();
// Runs a shell command, returns its exit status.
int run_command(const std::string& cmd);

}  // namespace offnet::test
