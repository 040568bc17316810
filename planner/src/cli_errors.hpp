// What vap-plan and vap-stats make of an error, alike: a bad argument or an
// unreadable input exits kExitInvalid ("TOOL: error: ...", a bad argument
// adds "(try TOOL --help)"), a task file's error is printed as it is (it
// names the file, line and field), anything else exits kExitFailure.
#pragma once

#include <exception>
#include <ostream>
#include <string>

#include "planner/session_stats.hpp"
#include "planner/task_loader.hpp"
#include "planner/vap_plan_cli.hpp"

namespace vap::planner::cli {

// A bad command line: the message says which argument and why.
struct UsageError {
  std::string message;
};

// Runs `body` (returning the exit code) and turns what it throws into the
// message and exit code above.
template <class Body>
int run_reporting_errors(const std::string& tool, std::ostream& err, Body&& body) {
  try {
    return body();
  } catch (const UsageError& e) {
    err << tool << ": error: " << e.message << "\n(try " << tool << " --help)\n";
    return kExitInvalid;
  } catch (const TaskError& e) {
    err << e.what() << "\n";
    return kExitInvalid;
  } catch (const SessionInputError& e) {
    err << tool << ": error: " << e.what() << "\n";
    return kExitInvalid;
  } catch (const std::exception& e) {
    err << tool << ": error: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace vap::planner::cli
