// The `vap-vision` command: runs the perception
// pipeline on one colour image (and optionally an aligned depth image) and
// prints the objects, distances and stage timings as text or JSON; optionally
// writes an annotated copy of the frame. Callable in-process so tests can run
// it without spawning a shell.
#pragma once

#include <ostream>
#include <string>
#include <vector>

namespace vap::vision {

// Exit codes of vap-vision.
constexpr int kVisionExitOk = 0;
constexpr int kVisionExitFailure = 1;  // anything unexpected
constexpr int kVisionExitInvalid = 2;  // invalid arguments or input files

// `args` excludes the program name.
int run_vap_vision(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace vap::vision
