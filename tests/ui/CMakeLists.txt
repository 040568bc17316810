# Widget tests: real widgets rendered offscreen (QT_QPA_PLATFORM=offscreen),
# driven with Qt Test's input functions, asserted with GoogleTest.
find_package(Qt6 REQUIRED COMPONENTS Test)
add_library(vap_ui_test_fixtures STATIC hud_fixtures.hpp hud_fixtures.cpp)
target_link_libraries(vap_ui_test_fixtures PUBLIC vap::ui PRIVATE vap::warnings)

add_executable(ui_tests
  ui_test_main.cpp
  image_convert_test.cpp
  camera_hud_test.cpp
  plan_panels_test.cpp
  experimenter_panel_test.cpp
  task_strip_test.cpp
  main_window_keys_test.cpp
)
target_link_libraries(ui_tests PRIVATE vap_ui_test_fixtures vap::ui Qt6::Test GTest::gtest vap::warnings)
target_compile_definitions(ui_tests PRIVATE
  VAP_TASKS_DIR="${PROJECT_SOURCE_DIR}/resources/tasks"
  VAP_UI_SCREENSHOT_DIR="${CMAKE_CURRENT_BINARY_DIR}/screenshots")
gtest_discover_tests(ui_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "QT_QPA_PLATFORM=offscreen")

# The HUD paint benchmark: built, not a test (prints, asserts nothing).
add_executable(ui_bench ui_bench.cpp)
target_link_libraries(ui_bench PRIVATE vap_ui_test_fixtures vap::ui vap::warnings)
target_include_directories(ui_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
