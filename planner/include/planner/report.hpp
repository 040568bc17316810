// What `vap-plan` prints (docs/task-files.md §10): the text tables and the JSON that
// other tools parse.
#pragma once

#include <ostream>
#include <string>

#include "planner/analysis.hpp"
#include "planner/task.hpp"

namespace vap::planner {

void write_analysis_text(std::ostream& out, const Task& task, const Analysis& analysis);
void write_analysis_json(std::ostream& out, const Task& task, const Analysis& analysis);

void write_evaluation_text(std::ostream& out, const Task& task, const Plan& plan, const Evaluation& evaluation);
void write_evaluation_json(std::ostream& out, const Task& task, const Evaluation& evaluation);

// A number as JSON writes it (shortest round-trip form, "16.0" for an
// integral value), or "null" when not finite; vap-stats --into writes
// estimates into task files with it.
std::string json_number(double value);

}  // namespace vap::planner
