# minemap_ros: the live ROS 1 node (built only with ROS 1). ros_node.cpp includes ROS headers and
# is C++17; live_setup.cpp maps its parameters onto the pipeline's config as C++20.
add_library(minemap_ros_setup STATIC live_setup.cpp)
target_link_libraries(minemap_ros_setup PUBLIC minemap::pipeline minemap::io spdlog::spdlog)
target_include_directories(minemap_ros_setup PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
minemap_target_defaults(minemap_ros_setup)

add_executable(minemap_ros ros_node.cpp)
target_link_libraries(minemap_ros PRIVATE minemap_ros_setup minemap::ros1 minemap_ros1_node)
minemap_target_defaults(minemap_ros)
minemap_ros1_cxx17(minemap_ros)

# A package folder roslaunch finds (ROS_PACKAGE_PATH=${CMAKE_BINARY_DIR}/ros).
set(ros_package ${CMAKE_BINARY_DIR}/ros/minemap)
file(MAKE_DIRECTORY ${ros_package}/launch)
configure_file(package.xml ${ros_package}/package.xml COPYONLY)
configure_file(launch/minemap.launch ${ros_package}/launch/minemap.launch COPYONLY)
add_custom_command(TARGET minemap_ros POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E create_symlink $<TARGET_FILE:minemap_ros> ${ros_package}/minemap_ros)
