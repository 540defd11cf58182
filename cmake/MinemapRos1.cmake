# ROS 1 from Debian 12's packages (scripts/install-deps.sh --ros), found by header and library
# name. Not through the packages' catkin CMake configs: rosbag_storage's pulls in pluginlib's,
# which runs ament's Python at configure time and fails on any other python3 first in PATH.
# ROS 1's message headers do not compile as C++20 (std::allocator<void>::rebind is gone), so
# whatever includes a ROS header is built as C++17 (minemap_ros1_cxx17) and sees the library only
# through headers that include none.
# Defines MINEMAP_ROS1_FOUND and two interface targets:
#   minemap_ros1_bag   rosbag_storage and the message headers (reading and writing bags)
#   minemap_ros1_node  roscpp, tf2_ros and message_filters on top (the live node)

set(MINEMAP_ROS1_FOUND OFF)
set(_ros1_missing)
foreach(header rosbag/bag.h sensor_msgs/Image.h sensor_msgs/CameraInfo.h
               sensor_msgs/PointCloud2.h geometry_msgs/PoseStamped.h nav_msgs/Path.h
               nav_msgs/OccupancyGrid.h std_msgs/String.h std_srvs/Trigger.h ros/ros.h
               message_filters/synchronizer.h tf2_ros/transform_broadcaster.h)
  string(MAKE_C_IDENTIFIER "${header}" _var)
  find_path(MINEMAP_ROS1_${_var} ${header})
  if(NOT MINEMAP_ROS1_${_var})
    list(APPEND _ros1_missing ${header})
  endif()
endforeach()
set(_ros1_bag_libs rosbag_storage roscpp_serialization rostime cpp_common console_bridge)
set(_ros1_node_libs roscpp rosconsole xmlrpcpp message_filters tf2_ros tf2)
foreach(lib ${_ros1_bag_libs} ${_ros1_node_libs})
  find_library(MINEMAP_ROS1_LIB_${lib} ${lib})
  if(NOT MINEMAP_ROS1_LIB_${lib})
    list(APPEND _ros1_missing lib${lib})
  endif()
endforeach()
find_package(Boost QUIET)  # the ROS headers use Boost's
if(NOT Boost_FOUND)
  list(APPEND _ros1_missing boost)
endif()

if(_ros1_missing)
  list(JOIN _ros1_missing ", " _ros1_missing_text)
  message(STATUS "minemap: ROS 1 not found (missing ${_ros1_missing_text}): no --bag, no minemap_ros, "
                 "no ROS tests; scripts/install-deps.sh --ros (or make ros) installs it")
  return()
endif()

set(MINEMAP_ROS1_FOUND ON)
add_library(minemap_ros1_bag INTERFACE)
target_link_libraries(minemap_ros1_bag INTERFACE Boost::headers)
# rosbag/bag.h includes pluginlib, which Debian ships in ament's layout (include/<pkg>/<pkg>/).
foreach(pkg pluginlib class_loader rcpputils rcutils ament_index_cpp)
  if(IS_DIRECTORY /usr/include/${pkg}/${pkg})
    target_include_directories(minemap_ros1_bag SYSTEM INTERFACE /usr/include/${pkg})
  endif()
endforeach()
foreach(lib ${_ros1_bag_libs})
  target_link_libraries(minemap_ros1_bag INTERFACE ${MINEMAP_ROS1_LIB_${lib}})
endforeach()
add_library(minemap_ros1_node INTERFACE)
target_link_libraries(minemap_ros1_node INTERFACE minemap_ros1_bag)
foreach(lib ${_ros1_node_libs})
  target_link_libraries(minemap_ros1_node INTERFACE ${MINEMAP_ROS1_LIB_${lib}})
endforeach()
message(STATUS "minemap: ROS 1 found: building --bag, dataset from-bag, minemap_ros and the ros tests")

# A target that includes ROS headers: C++17, the project's warnings.
function(minemap_ros1_cxx17 target)
  set_target_properties(${target} PROPERTIES CXX_STANDARD 17 CXX_STANDARD_REQUIRED ON)
endfunction()
