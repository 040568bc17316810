// Reading task files (docs/task-files.md §2) with every validation rule of §2.
// Input is untrusted: every failure is a TaskError naming file, line and
// column; nothing else escapes.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

#include "planner/task.hpp"

namespace vap::planner {

constexpr std::size_t kMaxTaskFileBytes = 16u * 1024u * 1024u;
// Most YAML nodes a task file may hold, counting each alias as a full copy of
// what it names (yaml-cpp's tree costs some hundred bytes a node, and aliases
// can expand a small file exponentially).
constexpr std::size_t kMaxYamlNodes = 1000000;

class TaskError : public std::runtime_error {
 public:
  TaskError(std::string file, SourceLocation location, const std::string& message);

  const std::string& file() const { return file_; }
  SourceLocation location() const { return location_; }
  const std::string& message() const { return message_; }

 private:
  std::string file_;
  SourceLocation location_;
  std::string message_;
};

// Parses and validates a task. `file` only labels error messages.
Task parse_task(const std::string& text, const std::string& file);

// The text of the task file at `path`, at most kMaxTaskFileBytes; TaskError
// (at 1:1) when it cannot be opened or read, or is over the limit.
std::string read_task_text(const std::string& path);

// Reads `path` (read_task_text) and parses it.
Task load_task_file(const std::string& path);

}  // namespace vap::planner
