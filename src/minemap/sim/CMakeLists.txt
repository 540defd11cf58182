minemap_module(sim
  SOURCES cell_geometry.cpp world.cpp roadway.cpp course.cpp rig.cpp render.cpp occupancy_grid.cpp recording.cpp scan.cpp scan_render.cpp
  DEPS minemap::geometry minemap::io minemap::cloud opencv_core TBB::tbb
       spdlog::spdlog nlohmann_json::nlohmann_json)
# errno-free sqrt lets the ray casting kernels inline it.
target_compile_options(minemap_sim PRIVATE -fno-math-errno)
