minemap_module(occupancy
  SOURCES occupancy_map.cpp ray_integration.cpp dense_walk.cpp map_update.cpp map_queries.cpp map_file.cpp octomap_interop.cpp benchmark.cpp
  DEPS minemap::geometry minemap::cloud minemap::io TBB::tbb nlohmann_json::nlohmann_json ${OCTOMAP_LIBRARIES})
target_include_directories(minemap_occupancy SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
