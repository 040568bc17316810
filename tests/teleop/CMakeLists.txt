add_executable(teleop_tests
  axis_test.cpp
  control_loop_test.cpp
  controllers_test.cpp
  joystick_loop_test.cpp
  joystick_test.cpp
  keyboard_input_test.cpp
  mapping_test.cpp
  modes_test.cpp
  safety_test.cpp
  teleop_config_test.cpp
)
target_link_libraries(teleop_tests PRIVATE vap::teleop GTest::gtest_main vap::warnings)
target_compile_definitions(teleop_tests PRIVATE VAP_RESOURCES_DIR="${PROJECT_SOURCE_DIR}/resources")
# SDL's dummy video driver and no audio: the joystick subsystem needs neither.
gtest_discover_tests(teleop_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "SDL_VIDEODRIVER=dummy;SDL_AUDIODRIVER=dummy")

add_executable(teleop_bench teleop_bench.cpp)
target_link_libraries(teleop_bench PRIVATE vap::teleop vap::warnings)
target_include_directories(teleop_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
