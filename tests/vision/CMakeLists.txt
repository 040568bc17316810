add_executable(vision_tests
  background_difference_test.cpp
  color_segmentation_test.cpp
  depth_test.cpp
  evaluation_test.cpp
  fusion_test.cpp
  grasp_test.cpp
  identification_test.cpp
  pipeline_test.cpp
  tabletop_renderer_test.cpp
  tracking_test.cpp
  vap_vision_cli_test.cpp
)
target_link_libraries(vision_tests PRIVATE vap::vision GTest::gtest_main vap::warnings)
target_compile_definitions(vision_tests PRIVATE VAP_VISION_EXE="$<TARGET_FILE:vap-vision>")
add_dependencies(vision_tests vap-vision)
gtest_discover_tests(vision_tests DISCOVERY_TIMEOUT 60)

add_executable(vision_bench vision_bench.cpp)
target_link_libraries(vision_bench PRIVATE vap::vision vap::warnings)
target_include_directories(vision_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
