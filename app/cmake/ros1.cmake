# ROS 1 (roscpp) from Debian 12, found directly: the ROS 1 CMake config files
# pull in Debian's ROS 2 pluginlib, whose CMake needs ament/catkin Python
# modules. Messages are header-only.
# Defines vap::ros1, the only target that carries ROS headers; app/ links it
# into exactly the adapter and the simulator node.
#
# rosbag (for the BagRecorder): librosbag_storage (rosbag::Bag, View),
# libtopic_tools (topic_tools::ShapeShifter), and what their headers call
# directly: roslz4, bz2 (rosbag/stream.h) and console_bridge (logging macros in
# rosbag/bag.h templates). rosbag/bag.h includes Debian's ROS 2
# <pluginlib/class_loader.hpp>, which lives in /usr/include/pluginlib/ and
# pulls class_loader, rcpputils, rcutils and ament_index_cpp headers, each in
# its own /usr/include/<name>/ folder: those folders are added as SYSTEM
# include directories (headers only; nothing links against them).
set(_vap_ros1_libs roscpp rosconsole roscpp_serialization rostime xmlrpcpp cpp_common cv_bridge
                   rosbag_storage topic_tools roslz4 console_bridge bz2)
set(_vap_ros1_paths)
foreach(lib IN LISTS _vap_ros1_libs)
  find_library(VAP_ROS1_${lib} NAMES ${lib} REQUIRED)
  list(APPEND _vap_ros1_paths ${VAP_ROS1_${lib}})
endforeach()
find_path(VAP_ROS1_INCLUDE ros/ros.h REQUIRED)
foreach(header sensor_msgs/Image.h geometry_msgs/Twist.h std_msgs/Bool.h std_srvs/Trigger.h
               diagnostic_msgs/DiagnosticArray.h cv_bridge/cv_bridge.h rosbag/bag.h rosbag/view.h
               topic_tools/shape_shifter.h roslz4/lz4s.h bzlib.h)
  find_path(_vap_found_${header} ${header} REQUIRED)
endforeach()
# The ROS 2 headers behind rosbag/bag.h (see above), each under its own folder.
set(_vap_ros1_extra_includes)
foreach(pair pluginlib:pluginlib/class_loader.hpp class_loader:class_loader/class_loader.hpp
             rcpputils:rcpputils/shared_library.hpp rcutils:rcutils/types.h
             ament_index_cpp:ament_index_cpp/get_package_prefix.hpp)
  string(REPLACE ":" ";" _vap_pair "${pair}")
  list(GET _vap_pair 0 _vap_dir)
  list(GET _vap_pair 1 _vap_file)
  find_path(VAP_ROS1_INCLUDE_${_vap_dir} ${_vap_file} PATH_SUFFIXES ${_vap_dir} REQUIRED)
  list(APPEND _vap_ros1_extra_includes ${VAP_ROS1_INCLUDE_${_vap_dir}})
endforeach()
find_package(Boost REQUIRED COMPONENTS system thread)

add_library(vap_ros1 INTERFACE)
add_library(vap::ros1 ALIAS vap_ros1)
target_include_directories(vap_ros1 SYSTEM INTERFACE ${VAP_ROS1_INCLUDE} ${_vap_ros1_extra_includes})
target_link_libraries(vap_ros1 INTERFACE ${_vap_ros1_paths} Boost::system Boost::thread)
