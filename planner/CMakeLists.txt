find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

add_library(vap_planner STATIC
  src/analysis.cpp
  src/assumptions.cpp
  src/atomic_file.cpp
  src/evaluator.cpp
  src/executive.cpp
  src/report.cpp
  src/session_stats.cpp
  src/task.cpp
  src/task_loader.cpp
  src/uncertainty.cpp
  src/vap_plan_cli.cpp
  src/vap_stats_cli.cpp
)
add_library(vap::planner ALIAS vap_planner)
target_include_directories(vap_planner PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(vap_planner PRIVATE Eigen3::Eigen yaml-cpp nlohmann_json::nlohmann_json vap::warnings)
