// session::write_file_atomic: the one atomic file replacement of the project
// (temporary file + fsync + rename + fsync of the folder), shared with
// vap-stats, which lives in the planner library. The recorder writes
// session.json with it; the station saves task files with it.
#pragma once

#include "planner/atomic_file.hpp"

namespace vap::session {

using planner::write_file_atomic;

}  // namespace vap::session
