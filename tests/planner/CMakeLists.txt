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
  evaluator_test.cpp
  property_test.cpp
  task_loader_test.cpp
  malformed_corpus_test.cpp
  mutation_test.cpp
  vap_plan_cli_test.cpp
  examples_test.cpp
)
target_link_libraries(planner_tests PRIVATE vap_planner_test_support GTest::gtest_main vap::warnings)
target_compile_definitions(planner_tests PRIVATE
  VAP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  VAP_TASKS_DIR="${PROJECT_SOURCE_DIR}/resources/tasks")
gtest_discover_tests(planner_tests DISCOVERY_TIMEOUT 60)

# The libFuzzer entry point, built here as a plain program that replays a
# corpus (so it builds and runs in CI with any compiler); scripts/fuzz builds
# it with clang -fsanitize=fuzzer for real fuzzing.
add_executable(task_loader_fuzz_replay fuzz_task_loader.cpp fuzz_replay_main.cpp)
target_link_libraries(task_loader_fuzz_replay PRIVATE vap::planner vap::warnings)
add_test(NAME task_loader_fuzz_replay
  COMMAND task_loader_fuzz_replay ${CMAKE_CURRENT_SOURCE_DIR}/data/bad ${PROJECT_SOURCE_DIR}/resources/tasks)

add_executable(planner_bench planner_bench.cpp)
target_link_libraries(planner_bench PRIVATE vap_planner_test_support vap::warnings)
target_compile_definitions(planner_bench PRIVATE VAP_TASKS_DIR="${PROJECT_SOURCE_DIR}/resources/tasks")
