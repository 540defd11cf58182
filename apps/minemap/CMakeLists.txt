# The one minemap CLI: thin wrappers that parse flags and call the library.
# With ROS 1 (MINEMAP_ROS1_FOUND) the --bag flags and `dataset` come from bag_support_ros1.cpp.
if(MINEMAP_ROS1_FOUND)
  set(bag_support bag_support_ros1.cpp)
else()
  set(bag_support bag_support_none.cpp)
endif()
add_executable(minemap main.cpp cli_support.cpp eval_command.cpp cloud_command.cpp demo_command.cpp
                       slam_command.cpp map_command.cpp sim_command.cpp
                       calib_command.cpp depth_command.cpp bench_command.cpp feasible_command.cpp
                       run_command.cpp vocab_command.cpp ${bag_support})
target_link_libraries(minemap PRIVATE minemap::io minemap::cloud minemap::eval minemap::report
                                      minemap::slam minemap::occupancy minemap::sim
                                      minemap::calib minemap::depth minemap::feasible minemap::pipeline
                                      CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)
if(MINEMAP_ROS1_FOUND)
  target_link_libraries(minemap PRIVATE minemap::ros1)
endif()
minemap_target_defaults(minemap)
