# App tests: the simulated world without ROS, and the ROS integration tests,
# each of which starts its own roscore on a free port (ros_harness.hpp).
find_package(nlohmann_json 3 REQUIRED)
add_executable(app_tests
  pick_closed_loop_test.cpp
  ros_link_test.cpp
  sim_robot_test.cpp
  sim_world_test.cpp
  scene_profile_test.cpp
  station_cli_test.cpp
  station_exe_test.cpp
  recorder_test.cpp
  bag_recorder_test.cpp
)
target_link_libraries(app_tests PRIVATE vap_sim vap_link vap_support vap_behaviors vap_session nlohmann_json::nlohmann_json GTest::gtest_main vap::warnings)
# Writes sessions until killed: the recorder's crash-safety test (recorder_test.cpp).
add_executable(session_crash_driver session_crash_driver.cpp)
target_link_libraries(session_crash_driver PRIVATE vap_session vap::warnings)

target_compile_definitions(app_tests PRIVATE
  VAP_SESSION_CRASH_DRIVER_EXE="$<TARGET_FILE:session_crash_driver>"
  VAP_SIM_ROBOT_EXE="$<TARGET_FILE:vap-sim-robot>"
  VAP_STATION_CLI_EXE="$<TARGET_FILE:vap-station-cli>"
  VAP_STATION_EXE="$<TARGET_FILE:vap-station>"
  VAP_RESOURCES_DIR="${PROJECT_SOURCE_DIR}/resources")
add_dependencies(app_tests vap-sim-robot vap-station-cli vap-station session_crash_driver)
# ROS tests start processes; give them room and keep SDL headless.
gtest_discover_tests(app_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "SDL_VIDEODRIVER=dummy;SDL_AUDIODRIVER=dummy;ROS_LOG_DIR=/tmp/vap-ros-test-logs" TIMEOUT 300)

# The pick through ROS with vap-station-cli: real time, so alone.
add_executable(ros_pick_tests ros_pick_test.cpp)
target_link_libraries(ros_pick_tests PRIVATE vap_support GTest::gtest_main vap::warnings)
target_compile_definitions(ros_pick_tests PRIVATE
  VAP_SIM_ROBOT_EXE="$<TARGET_FILE:vap-sim-robot>"
  VAP_STATION_CLI_EXE="$<TARGET_FILE:vap-station-cli>")
add_dependencies(ros_pick_tests vap-sim-robot vap-station-cli)
gtest_discover_tests(ros_pick_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "SDL_VIDEODRIVER=dummy;SDL_AUDIODRIVER=dummy;ROS_LOG_DIR=/tmp/vap-ros-test-logs"
  TIMEOUT 300 RUN_SERIAL TRUE)

# The station end to end: real widgets offscreen, the controller and core in
# the test process, vap-sim-robot and roscore as processes.
# The trial flow without ROS or widgets: scripted clock, joystick and link; fast.
add_executable(trial_tests trial_runner_test.cpp subtask_bindings_test.cpp)
target_link_libraries(trial_tests PRIVATE vap_trial GTest::gtest_main vap::warnings)
target_compile_definitions(trial_tests PRIVATE VAP_RESOURCES_DIR="${PROJECT_SOURCE_DIR}/resources")
gtest_discover_tests(trial_tests DISCOVERY_TIMEOUT 60)

add_executable(station_tests station_e2e_test.cpp ${PROJECT_SOURCE_DIR}/tests/ui/ui_test_main.cpp)
find_package(Qt6 REQUIRED COMPONENTS Test)
target_link_libraries(station_tests PRIVATE vap_station_ui vap_support Qt6::Test GTest::gtest vap::warnings)
target_compile_definitions(station_tests PRIVATE
  VAP_SIM_ROBOT_EXE="$<TARGET_FILE:vap-sim-robot>"
  VAP_STATS_EXE="$<TARGET_FILE:vap-stats>"
  VAP_PLAN_EXE="$<TARGET_FILE:vap-plan>"
  VAP_RESOURCES_DIR="${PROJECT_SOURCE_DIR}/resources"
  VAP_SCREENSHOT_DIR="${CMAKE_CURRENT_BINARY_DIR}")
add_dependencies(station_tests vap-sim-robot vap-stats vap-plan)
# Whole trials in real time on a 2-core machine: alone, so that another test's
# load cannot starve the 30 Hz loop (seen: a grasp closed 5 cm high with three
# trials at once).
gtest_discover_tests(station_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "QT_QPA_PLATFORM=offscreen;SDL_VIDEODRIVER=dummy;SDL_AUDIODRIVER=dummy;ROS_LOG_DIR=/tmp/vap-ros-test-logs"
  TIMEOUT 300 RUN_SERIAL TRUE)

foreach(mode headless window)
  add_test(NAME SimStack.RunsTheSimulatorAndStationAndCleansUp.${mode}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_stack_test.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR} ${mode})
  set_tests_properties(SimStack.RunsTheSimulatorAndStationAndCleansUp.${mode} PROPERTIES TIMEOUT 180
    ENVIRONMENT "SDL_VIDEODRIVER=dummy;SDL_AUDIODRIVER=dummy;ROS_LOG_DIR=/tmp/vap-ros-test-logs")
endforeach()
add_test(NAME SimStack.ExternalMasterGetsNoSimulatorUnlessSim
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_stack_test.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR} external)
add_test(NAME SimStack.PrivateStackListensOnLoopbackOnly
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_stack_test.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR} loopback)
add_test(NAME SimStack.SigtermAndSigintStopEverythingWithin5s
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_stack_test.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR} signals)
add_test(NAME SimStack.ClutteredGivesTheWindowStationTheClutteredTask
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_stack_test.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR} task)
set_tests_properties(SimStack.ExternalMasterGetsNoSimulatorUnlessSim SimStack.PrivateStackListensOnLoopbackOnly
  SimStack.SigtermAndSigintStopEverythingWithin5s SimStack.ClutteredGivesTheWindowStationTheClutteredTask
  PROPERTIES TIMEOUT 180
  ENVIRONMENT "SDL_VIDEODRIVER=dummy;SDL_AUDIODRIVER=dummy;ROS_LOG_DIR=/tmp/vap-ros-test-logs")

add_test(NAME SimSession.LaunchFileStartsSimulatorAndStation
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_session_launch_test.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(SimSession.LaunchFileStartsSimulatorAndStation PROPERTIES TIMEOUT 180
  ENVIRONMENT "SDL_VIDEODRIVER=dummy;SDL_AUDIODRIVER=dummy;ROS_LOG_DIR=/tmp/vap-ros-test-logs")
add_subdirectory(bench)

# The simulated operator's model (no ROS, no Qt).
add_executable(operator_tests sim_operator_test.cpp)
target_link_libraries(operator_tests PRIVATE vap_operator vap_sim GTest::gtest_main vap::warnings)
target_compile_definitions(operator_tests PRIVATE VAP_RESOURCES_DIR="${PROJECT_SOURCE_DIR}/resources")
gtest_discover_tests(operator_tests DISCOVERY_TIMEOUT 60)

# Studies in lockstep: the rig, protocols, the study runner and its report,
# and vap-study itself.
add_executable(study_tests trial_rig_test.cpp protocol_test.cpp study_test.cpp report_test.cpp
                           pick_scene_regression_test.cpp scene_replay.cpp clutter_autonomous_test.cpp
                           clutter_operator_test.cpp)
target_link_libraries(study_tests PRIVATE vap_study vap_study_report nlohmann_json::nlohmann_json GTest::gtest_main
                                  vap::warnings)
target_compile_definitions(study_tests PRIVATE
  VAP_RESOURCES_DIR="${PROJECT_SOURCE_DIR}/resources"
  VAP_STUDY_EXE="$<TARGET_FILE:vap-study>"
  VAP_STATS_EXE="$<TARGET_FILE:vap-stats>"
  VAP_PLAN_EXE="$<TARGET_FILE:vap-plan>")
add_dependencies(study_tests vap-study vap-stats vap-plan)
gtest_discover_tests(study_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "QT_QPA_PLATFORM=offscreen" TIMEOUT 900)

# vap-study's ROS mode on a tiny study: its own roscore on a free port and
# vap-sim-robot on simulated time, so it may run beside other tests (label
# ros: `ctest -L ros`).
add_executable(study_ros_tests study_ros_test.cpp)
target_link_libraries(study_ros_tests PRIVATE vap_study nlohmann_json::nlohmann_json GTest::gtest_main vap::warnings)
target_compile_definitions(study_ros_tests PRIVATE
  VAP_RESOURCES_DIR="${PROJECT_SOURCE_DIR}/resources"
  VAP_STUDY_EXE="$<TARGET_FILE:vap-study>"
  VAP_STATS_EXE="$<TARGET_FILE:vap-stats>"
  VAP_PLAN_EXE="$<TARGET_FILE:vap-plan>")
add_dependencies(study_ros_tests vap-study vap-sim-robot vap-stats vap-plan)
gtest_discover_tests(study_ros_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "QT_QPA_PLATFORM=offscreen;SDL_VIDEODRIVER=dummy;SDL_AUDIODRIVER=dummy" TIMEOUT 300
  LABELS ros)
