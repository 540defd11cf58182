minemap_test(occupancy_tests
  SOURCES ray_traversal_test.cpp dense_walk_test.cpp occupancy_map_test.cpp map_query_test.cpp map_file_test.cpp octomap_interop_test.cpp
  DEPS minemap::occupancy)
minemap_test(occupancy_cli_tests SOURCES map_cli_test.cpp DEPS minemap::occupancy nlohmann_json::nlohmann_json)
add_dependencies(occupancy_cli_tests minemap)
