find_package(GTest REQUIRED)
include(GoogleTest)
add_subdirectory(planner)
add_subdirectory(vision)
