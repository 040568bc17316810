add_executable(vap-stats vap_stats_main.cpp)
target_link_libraries(vap-stats PRIVATE vap::planner vap::warnings)

# Session recording: session.json + events.jsonl, crash-safe, and a recorder
# on its own thread for the GUI; no ROS, no Qt.
find_package(nlohmann_json 3 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(Threads REQUIRED)
add_library(vap_session STATIC session/recorder.cpp session/async_recorder.cpp)
target_include_directories(vap_session PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_session PUBLIC vap::planner Threads::Threads
                                  PRIVATE nlohmann_json::nlohmann_json OpenSSL::Crypto vap::warnings)

add_executable(vap-plan vap_plan_main.cpp)
target_link_libraries(vap-plan PRIVATE vap::planner vap::warnings)

add_executable(vap-vision vap_vision_main.cpp)
target_link_libraries(vap-vision PRIVATE vap::vision vap::warnings)

add_executable(vision-eval vision_eval_main.cpp)
target_link_libraries(vision-eval PRIVATE vap::vision vap::warnings)

# Child processes and a private roscore, for the programs that start their own
# ROS stack (vap-study's ROS mode) and the ROS tests; no ROS code.
add_library(vap_support STATIC support/processes.cpp)
target_include_directories(vap_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_support PRIVATE Threads::Threads vap::warnings)

# --- ROS link and simulated robot ---
include(cmake/ros1.cmake)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc)

# The simulated world without ROS: robot state, physics, rendering.
find_package(yaml-cpp REQUIRED)
add_library(vap_sim STATIC sim/sim_world.cpp sim/scene_profile.cpp)
target_include_directories(vap_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_sim PUBLIC vap::vision vap::teleop PRIVATE yaml-cpp vap::warnings)

# roscpp's XML-RPC server binds every interface whatever ROS_IP says; each
# ROS executable links its own loopback-aware bind (see the file), so nodes on
# a private loopback master cannot be reached from the network.
set(VAP_XMLRPC_BIND ${CMAKE_CURRENT_SOURCE_DIR}/link/xmlrpc_loopback_bind.cpp)
add_executable(vap-sim-robot vap_sim_robot_main.cpp sim/sim_node.cpp ${VAP_XMLRPC_BIND})
target_link_libraries(vap-sim-robot PRIVATE vap_sim vap::ros1 vap::warnings)
target_compile_definitions(vap-sim-robot PRIVATE VAP_RESOURCES_DIR="${PROJECT_SOURCE_DIR}/resources")
# roslaunch finds a node only inside a ROS package: the build tree holds one,
# <build>/ros/vap_station (the manifest plus a link to each node), for
# ROS_PACKAGE_PATH (resources/launch/sim_robot.launch).
set(VAP_ROS_PACKAGE_DIR ${CMAKE_BINARY_DIR}/ros/vap_station)
configure_file(${PROJECT_SOURCE_DIR}/resources/launch/package.xml ${VAP_ROS_PACKAGE_DIR}/package.xml COPYONLY)
add_custom_command(TARGET vap-sim-robot POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E create_symlink $<TARGET_FILE:vap-sim-robot> ${VAP_ROS_PACKAGE_DIR}/vap-sim-robot)

# The headless station core over a robot link interface (no ROS, no Qt).
add_library(vap_core STATIC core/station_core.cpp)
target_include_directories(vap_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_core PUBLIC vap::vision vap::teleop PRIVATE vap::warnings)

# The station side of the ROS link (the only station code that includes ros/).
add_library(vap_link STATIC link/link_config.cpp link/ros_link.cpp link/bag_recorder.cpp)
target_include_directories(vap_link PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_link PUBLIC vap_core vap::vision vap::teleop vap::ros1 PRIVATE nlohmann_json::nlohmann_json vap::warnings)

# Autonomous behaviours on the vision results (pure logic, no ROS).
add_library(vap_behaviors STATIC behaviors/pick_behavior.cpp behaviors/pick_runner.cpp)
target_include_directories(vap_behaviors PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_behaviors PUBLIC vap::vision vap::teleop PRIVATE vap::warnings)

add_executable(vap-station-cli vap_station_cli_main.cpp ${VAP_XMLRPC_BIND})
target_link_libraries(vap-station-cli PRIVATE vap_link vap_behaviors vap::warnings)
add_custom_command(TARGET vap-station-cli POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E create_symlink $<TARGET_FILE:vap-station-cli> ${VAP_ROS_PACKAGE_DIR}/vap-station-cli)

# The operator station: the controller between the core and the widgets
# (a library so the end-to-end tests run it in-process), and the executable.
# The trial flow without widgets or ROS (executive, pick runner, e-stop policy).
add_library(vap_trial STATIC station/subtask_bindings.cpp station/trial_runner.cpp)
target_include_directories(vap_trial PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_trial PUBLIC vap_behaviors vap::planner vap::teleop PRIVATE vap::warnings)
add_library(vap_station_ui STATIC station/station_controller.hpp station/station_controller.cpp)
set_target_properties(vap_station_ui PROPERTIES AUTOMOC ON)
target_include_directories(vap_station_ui PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_station_ui PUBLIC vap_trial vap_link vap_behaviors vap_session vap::ui vap::planner PRIVATE vap::warnings)

add_executable(vap-station vap_station_main.cpp ${VAP_XMLRPC_BIND})
set_target_properties(vap-station PROPERTIES AUTORCC ON)
target_sources(vap-station PRIVATE ${PROJECT_SOURCE_DIR}/resources/station.qrc)
target_link_libraries(vap-station PRIVATE vap_station_ui vap::warnings)
add_custom_command(TARGET vap-station POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E create_symlink $<TARGET_FILE:vap-station> ${VAP_ROS_PACKAGE_DIR}/vap-station)

# --- Studies: the simulated operator and vap-study ---
# The simulated operator (no ROS, no Qt): what a person sees in, joystick and
# clicks out.
add_library(vap_operator STATIC operator/sim_operator.cpp operator/population.cpp operator/human_model.cpp)
target_include_directories(vap_operator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_operator PUBLIC vap::vision vap::teleop PRIVATE vap::warnings)

# A study in lockstep (rig, protocol, phases); no ROS, no Qt.
add_library(vap_study STATIC study/rig_common.cpp study/trial_rig.cpp study/rig_joystick.cpp study/protocol.cpp study/study.cpp)
target_include_directories(vap_study PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_study PUBLIC vap_sim vap_trial vap_session vap_operator vap_behaviors vap::planner
                                PRIVATE yaml-cpp nlohmann_json::nlohmann_json vap::warnings)

# study.json, report.md and the cost curves (Qt Charts, offscreen).
find_package(Qt6 REQUIRED COMPONENTS Charts Gui Widgets)
add_library(vap_study_report STATIC study/report.cpp)
target_include_directories(vap_study_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_study_report PUBLIC Qt6::Charts Qt6::Gui Qt6::Widgets
                                       PRIVATE nlohmann_json::nlohmann_json vap::warnings)

# vap-study's ROS mode: the station's core over the ROS link against
# vap-sim-robot on a private roscore.
add_library(vap_study_ros STATIC study/ros_trial_rig.cpp)
target_include_directories(vap_study_ros PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(vap_study_ros PUBLIC vap_study vap_link vap_core vap_support PRIVATE vap::warnings)

add_executable(vap-study vap_study_main.cpp ${VAP_XMLRPC_BIND})
target_link_libraries(vap-study PRIVATE vap_study_ros vap_study_report vap::warnings)
add_dependencies(vap-study vap-sim-robot)  # the ROS mode runs it from vap-study's folder
