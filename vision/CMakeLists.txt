find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs objdetect video)

add_library(vap_vision STATIC
  src/background_difference.cpp
  src/color_segmentation.cpp
  src/depth.cpp
  src/evaluation.cpp
  src/fusion.cpp
  src/grasp.cpp
  src/identification.cpp
  src/pipeline.cpp
  src/tabletop_renderer.cpp
  src/tracking.cpp
  src/vap_vision_cli.cpp
)
add_library(vap::vision ALIAS vap_vision)
target_include_directories(vap_vision PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_include_directories(vap_vision SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(vap_vision PUBLIC ${OpenCV_LIBS} PRIVATE vap::warnings)
