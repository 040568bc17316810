// The `vap-plan` command (docs/task-files.md §10), callable in-process so tests can
// run it without spawning a shell.
#pragma once

#include <ostream>
#include <string>
#include <vector>

namespace vap::planner {

// Exit codes of vap-plan.
constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitInvalid = 2;

// `args` excludes the program name.
int run_vap_plan(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace vap::planner
