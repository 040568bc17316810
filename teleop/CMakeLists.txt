find_package(SDL2 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)

add_library(vap_teleop STATIC
  src/axis.cpp
  src/control_loop.cpp
  src/controllers.cpp
  src/joystick.cpp
  src/keyboard_input.cpp
  src/mapping.cpp
  src/modes.cpp
  src/safety.cpp
  src/teleop_config.cpp
  src/virtual_joystick.cpp
  src/yaml_reader.cpp
)
add_library(vap::teleop ALIAS vap_teleop)
target_include_directories(vap_teleop PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(vap_teleop PUBLIC SDL2::SDL2 Threads::Threads PRIVATE yaml-cpp vap::warnings)
