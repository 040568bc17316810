// libFuzzer entry point for the task loader (docs/task-files.md §3: input is
// untrusted; nothing may crash, hang or allocate without bound). A parsed
// task is analysed with a small exact limit and checked (task_invariants.hpp):
// a NaN or negative cost, an index out of range or any exception other than
// TaskError aborts. Built as a plain replay program for CTest
// (fuzz_replay_main.cpp) and with -fsanitize=fuzzer by scripts/fuzz.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "planner/task_loader.hpp"
#include "task_invariants.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace vap::planner;
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string file = "fuzz.yaml";
  try {
    const Task task = parse_task(text, file);
    const std::string broken = testing::check_task_invariants(task, 8);
    if (!broken.empty()) {
      std::fprintf(stderr, "task_loader_fuzz: invariant broken: %s\n", broken.c_str());
      std::abort();
    }
  } catch (const TaskError& e) {
    const std::string prefix = file + ":" + std::to_string(e.location().line) + ":" +
                               std::to_string(e.location().column) + ": error: ";
    if (e.location().line < 1 || e.location().column < 1 || std::string(e.what()).rfind(prefix, 0) != 0) {
      std::fprintf(stderr, "task_loader_fuzz: bad error location: %s\n", e.what());
      std::abort();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "task_loader_fuzz: unexpected exception: %s\n", e.what());
    std::abort();
  }
  return 0;
}
