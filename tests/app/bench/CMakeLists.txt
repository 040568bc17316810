# ROS link benchmark: owned by the bench helper.
#   link_bench   latency: image stamp -> vision result in the station, virtual
#                joystick -> Twist at a separate subscriber (twist_probe)
#   twist_probe  that subscriber: a roscpp node printing arm/cmd_vel changes
#   scripts/bench-link runs both against vap-sim-robot on a private roscore
#   and adds the CPU comparison with Debian's image_view.
add_executable(twist_probe twist_probe.cpp)
target_link_libraries(twist_probe PRIVATE vap::ros1 vap::warnings)

add_executable(link_bench link_bench.cpp)
target_link_libraries(link_bench PRIVATE vap_link vap::warnings)
target_include_directories(link_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/teleop)
target_compile_definitions(link_bench PRIVATE VAP_TWIST_PROBE_EXE="$<TARGET_FILE:twist_probe>")
add_dependencies(link_bench twist_probe)

# Smoke test of the whole benchmark: every metric line printed with numbers
# (never a timing judged). Fails, with a message, when image_view is missing.
add_test(NAME BenchLink.QuickRunPrintsEveryMetric
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bench_link_quick_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(BenchLink.QuickRunPrintsEveryMetric PROPERTIES TIMEOUT 120
  ENVIRONMENT "SDL_VIDEODRIVER=dummy;SDL_AUDIODRIVER=dummy;ROS_LOG_DIR=/tmp/vap-ros-test-logs;VAP_BUILD_DIR=${CMAKE_BINARY_DIR}")
