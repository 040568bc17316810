// The `vap-stats` command (docs/sessions.md, "Estimation"), callable
// in-process so tests can run it without spawning a shell. Exit codes as
// vap-plan's (vap_plan_cli.hpp): 0 ok, 2 bad arguments, unreadable files or
// (with --strict) a malformed line, 1 anything else.
#pragma once

#include <ostream>
#include <string>
#include <vector>

#include "planner/vap_plan_cli.hpp"

namespace vap::planner {

// `args` excludes the program name.
int run_vap_stats(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

}  // namespace vap::planner
