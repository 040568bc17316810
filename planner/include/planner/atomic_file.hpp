// Replacing a file so that a crash or a power cut leaves either the old or
// the new content, never a mix: the task files vap-stats writes, the task the
// station saves and the session recorder's session.json all go through here.
#pragma once

#include <string>
#include <string_view>

namespace vap::planner {

// Writes `text` to a temporary file in `path`'s folder, fsyncs it, renames it
// over `path` and fsyncs the folder. An existing `path` keeps its permission
// bits; a symbolic link at `path` is replaced, not followed. Returns "" on
// success, else what failed, naming the file ("/x/task.yaml: fsync: No space
// left on device"); on failure `path` is untouched and no temporary file is
// left behind.
std::string write_file_atomic(const std::string& path, std::string_view text);

}  // namespace vap::planner
