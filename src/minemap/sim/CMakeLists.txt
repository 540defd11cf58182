minemap_module(sim
  SOURCES cell_geometry.cpp world.cpp roadway.cpp rig.cpp render.cpp
  DEPS minemap::geometry minemap::io minemap::cloud opencv_core opencv_imgproc TBB::tbb
       spdlog::spdlog nlohmann_json::nlohmann_json)
