# ROS 1 (label ros; built only with ROS 1): the rosbag reader, the CLI on bags, and the live
# node against a real roscore. C++17: they include ROS headers.
minemap_test(ros1_bag_tests SOURCES bag_recording_test.cpp bag_cli_test.cpp
  DEPS minemap::ros1 LABELS ros)
minemap_ros1_cxx17(ros1_bag_tests)
add_dependencies(ros1_bag_tests minemap)

minemap_test(ros1_node_tests SOURCES node_test.cpp
  DEPS minemap::ros1 minemap_ros1_node nlohmann_json::nlohmann_json LABELS ros TIMEOUT 600)
minemap_ros1_cxx17(ros1_node_tests)
target_compile_definitions(ros1_node_tests PRIVATE MINEMAP_ROS_NODE_PATH="$<TARGET_FILE:minemap_ros>")
add_dependencies(ros1_node_tests minemap minemap_ros)
