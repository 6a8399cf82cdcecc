# zenea::rosbag: ROS 1 bags of revolutions, ground truth and mapped trajectories
# (docs/rosbag.md), through Debian's ROS 1 libraries (cmake/FindZeneaRosbag.cmake). Nothing else
# in zenea includes ROS.
find_package(ZeneaRosbag REQUIRED)
zenea_add_library(rosbag tools/rosbag SOURCES bag_file.cpp run_bag.cpp
                  HEADERS bag_file.hpp run_bag.hpp)
target_link_libraries(zenea_rosbag PUBLIC zenea::sensor PRIVATE ZeneaRosbag::rosbag)
# ROS 1's message headers use std::allocator<void>::rebind, which C++20 removed: the one file
# that includes them is C++17 (its header keeps to C++17, the rest of the library is C++20).
# A source with its own options is never merged into a unity unit.
set_source_files_properties(bag_file.cpp PROPERTIES COMPILE_OPTIONS -std=c++17
                                                    SKIP_UNITY_BUILD_INCLUSION ON)
