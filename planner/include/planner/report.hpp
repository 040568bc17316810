// What `vap-plan` prints (planner.md §6): the text tables and the JSON that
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

// A JSON number in its shortest round-trip form, or null when not finite.
std::string json_number(double value);
std::string json_string(const std::string& text);

}  // namespace vap::planner
