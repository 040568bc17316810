# ROS 1 (roscpp) from Debian 12, found directly: the ROS 1 CMake config files
# pull in Debian's ROS 2 pluginlib, whose CMake needs ament/catkin Python
# modules (shared/docs/environment.md, "Traps found"). Messages are header-only.
# Defines vap::ros1, the only target that carries ROS headers; app/ links it
# into exactly the adapter and the simulator node.
set(_vap_ros1_libs roscpp rosconsole roscpp_serialization rostime xmlrpcpp cpp_common cv_bridge)
set(_vap_ros1_paths)
foreach(lib IN LISTS _vap_ros1_libs)
  find_library(VAP_ROS1_${lib} NAMES ${lib} REQUIRED)
  list(APPEND _vap_ros1_paths ${VAP_ROS1_${lib}})
endforeach()
find_path(VAP_ROS1_INCLUDE ros/ros.h REQUIRED)
foreach(header sensor_msgs/Image.h geometry_msgs/Twist.h std_msgs/Bool.h std_srvs/Trigger.h
               diagnostic_msgs/DiagnosticArray.h cv_bridge/cv_bridge.h)
  find_path(_vap_found_${header} ${header} REQUIRED)
endforeach()
find_package(Boost REQUIRED COMPONENTS system thread)

add_library(vap_ros1 INTERFACE)
add_library(vap::ros1 ALIAS vap_ros1)
target_include_directories(vap_ros1 SYSTEM INTERFACE ${VAP_ROS1_INCLUDE})
target_link_libraries(vap_ros1 INTERFACE ${_vap_ros1_paths} Boost::system Boost::thread)
