# ROS 1's bag library and the message headers zenea writes (Debian's librosbag-dev,
# libsensor-msgs-dev, libnav-msgs-dev, libgeometry-msgs-dev, libtf2-msgs-dev), as one imported
# target ZeneaRosbag::rosbag. Debian's catkin package files cannot serve: rosbag_storage.pc
# requires a pluginlib.pc that no package ships, and the CMake configs need catkin, ament and the
# Python modules of a ROS build environment. rosbag/bag.h includes pluginlib's headers, which sit
# in per-package folders below /usr/include (hence the PATH_SUFFIXES).
set(_zenea_rosbag_headers
    rosbag/bag.h sensor_msgs/PointCloud2.h nav_msgs/Odometry.h nav_msgs/Path.h
    tf2_msgs/TFMessage.h pluginlib/class_loader.hpp class_loader/class_loader.hpp
    rcpputils/shared_library.hpp rcutils/shared_library.h
    ament_index_cpp/get_package_prefix.hpp)
set(_zenea_rosbag_required)
set(_zenea_rosbag_include_dirs)
foreach(header ${_zenea_rosbag_headers})
  string(MAKE_C_IDENTIFIER ${header} id)
  get_filename_component(package ${header} DIRECTORY)
  find_path(ZeneaRosbag_${id}_DIR ${header} PATH_SUFFIXES ${package})
  list(APPEND _zenea_rosbag_required ZeneaRosbag_${id}_DIR)
  list(APPEND _zenea_rosbag_include_dirs ${ZeneaRosbag_${id}_DIR})
endforeach()
set(_zenea_rosbag_libraries rosbag_storage roscpp_serialization rostime cpp_common console_bridge)
foreach(library ${_zenea_rosbag_libraries})
  find_library(ZeneaRosbag_${library}_LIBRARY ${library})
  list(APPEND _zenea_rosbag_required ZeneaRosbag_${library}_LIBRARY)
endforeach()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(ZeneaRosbag REQUIRED_VARS ${_zenea_rosbag_required})
if(ZeneaRosbag_FOUND AND NOT TARGET ZeneaRosbag::rosbag)
  list(REMOVE_DUPLICATES _zenea_rosbag_include_dirs)
  add_library(ZeneaRosbag::rosbag INTERFACE IMPORTED)
  set_target_properties(ZeneaRosbag::rosbag PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${_zenea_rosbag_include_dirs}")
  foreach(library ${_zenea_rosbag_libraries})
    target_link_libraries(ZeneaRosbag::rosbag INTERFACE ${ZeneaRosbag_${library}_LIBRARY})
  endforeach()
endif()
