minemap_module(feasible
  SOURCES distance_field.cpp distance_field_update.cpp floor_grid.cpp footprint.cpp planner.cpp top_view.cpp esdf_file.cpp domain.cpp truth.cpp
  DEPS minemap::geometry minemap::io minemap::occupancy TBB::tbb opencv_imgproc opencv_imgcodecs nlohmann_json::nlohmann_json)
