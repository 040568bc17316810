cmake_minimum_required(VERSION 3.22)
project(vap_station VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

option(VAP_BUILD_TESTS "Build the tests and benchmarks" ON)

# Warnings for our own targets only (never for third-party headers).
add_library(vap_warnings INTERFACE)
add_library(vap::warnings ALIAS vap_warnings)
target_compile_options(vap_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion)

add_subdirectory(planner)
add_subdirectory(vision)
add_subdirectory(teleop)
add_subdirectory(ui)
add_subdirectory(app)

if(VAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
