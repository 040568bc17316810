# Test support shared by the tests and the benchmark: a seeded generator of
# valid random tasks and an independent reference solver.
add_library(vap_planner_test_support STATIC
  random_task.cpp
  reference_solver.cpp
)
target_include_directories(vap_planner_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_planner_test_support PUBLIC vap::planner PRIVATE vap::warnings)

add_executable(planner_tests
  analysis_test.cpp
  assumptions_test.cpp
  uncertainty_test.cpp
  evaluator_test.cpp
  executive_test.cpp
  session_stats_test.cpp
  node_estimates_test.cpp
  property_test.cpp
  task_loader_test.cpp
  malformed_corpus_test.cpp
  mutation_test.cpp
  vap_plan_cli_test.cpp
  examples_test.cpp
)
find_package(nlohmann_json 3 REQUIRED)  # session_stats_test reads vap-stats --json in key order
target_link_libraries(planner_tests PRIVATE vap_planner_test_support GTest::gtest_main nlohmann_json::nlohmann_json
                                            vap::warnings)
target_compile_definitions(planner_tests PRIVATE
  VAP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  VAP_TASKS_DIR="${PROJECT_SOURCE_DIR}/resources/tasks"
  VAP_PLAN_EXE="$<TARGET_FILE:vap-plan>"
  VAP_STATS_EXE="$<TARGET_FILE:vap-stats>")
# The corpus and CLI tests run the real vap-plan and vap-stats.
add_dependencies(planner_tests vap-plan vap-stats)
gtest_discover_tests(planner_tests DISCOVERY_TIMEOUT 60)

# The libFuzzer entry point, built here as a plain program that replays a
# corpus (so it builds and runs in CI with any compiler); scripts/fuzz builds
# it with clang -fsanitize=fuzzer for real fuzzing.
add_executable(task_loader_fuzz_replay fuzz_task_loader.cpp fuzz_replay_main.cpp)
target_link_libraries(task_loader_fuzz_replay PRIVATE vap::planner vap::warnings)
add_test(NAME task_loader_fuzz_replay
  COMMAND task_loader_fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/data/bad ${CMAKE_CURRENT_SOURCE_DIR}/data/good
          ${PROJECT_SOURCE_DIR}/resources/tasks)

# The real fuzz target (scripts/fuzz): configure with clang++, -DVAP_FUZZ=ON
# and the sanitizer flags in CMAKE_CXX_FLAGS, so the planner is instrumented too.
option(VAP_FUZZ "Build the libFuzzer target task_loader_fuzz (needs clang)" OFF)
if(VAP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "VAP_FUZZ needs clang++ (libFuzzer), not ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_executable(task_loader_fuzz fuzz_task_loader.cpp)
  target_compile_options(task_loader_fuzz PRIVATE -fsanitize=fuzzer)
  target_link_options(task_loader_fuzz PRIVATE -fsanitize=fuzzer)
  target_link_libraries(task_loader_fuzz PRIVATE vap::planner vap::warnings)
endif()

add_executable(planner_bench planner_bench.cpp)
target_link_libraries(planner_bench PRIVATE vap_planner_test_support vap::warnings)
target_include_directories(planner_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_compile_definitions(planner_bench PRIVATE VAP_TASKS_DIR="${PROJECT_SOURCE_DIR}/resources/tasks")
