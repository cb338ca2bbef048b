# ROS 1 bags (Debian's ROS packages, no catkin): rosbag_storage reads and writes the files,
# roscpp_serialization and the message packages (header-only) (de)serialize the messages.
# Their headers are included by io/bag_reader.cpp and io/result_bag.cpp only. Included by the main
# build and by fuzz/ (fuzz_bag); sets ROS_BAG_LIBRARIES and LIDVEL_ROSBAG_EXTRA_INCLUDES.
set(ROS_BAG_LIBRARIES)
foreach(lib rosbag_storage roscpp_serialization rostime cpp_common console_bridge roslz4 bz2)
  find_library(LIDVEL_ROS_${lib} ${lib} REQUIRED)
  list(APPEND ROS_BAG_LIBRARIES ${LIDVEL_ROS_${lib}})
endforeach()
find_path(LIDVEL_ROSBAG_INCLUDE rosbag/bag.h REQUIRED)
find_path(LIDVEL_ROS_MSGS_INCLUDE sensor_msgs/PointCloud2.h REQUIRED)
# rosbag/bag.h includes pluginlib (for its encryption plugins), which Debian installs with the
# ROS 2 layout (include/<pkg>/<pkg>/), pulling class_loader, rcpputils, rcutils, ament_index_cpp.
set(LIDVEL_ROSBAG_EXTRA_INCLUDES)
foreach(pair "pluginlib;pluginlib/class_loader.hpp" "class_loader;class_loader/class_loader.hpp"
             "rcpputils;rcpputils/shared_library.hpp" "rcutils;rcutils/types.h"
             "ament_index_cpp;ament_index_cpp/get_package_prefix.hpp")
  list(GET pair 0 pkg)
  list(GET pair 1 header)
  find_path(LIDVEL_INCLUDE_${pkg} ${header} PATH_SUFFIXES ${pkg} REQUIRED)
  list(APPEND LIDVEL_ROSBAG_EXTRA_INCLUDES ${LIDVEL_INCLUDE_${pkg}})
endforeach()
