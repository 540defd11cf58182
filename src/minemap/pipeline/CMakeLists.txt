minemap_module(pipeline
  SOURCES feasible_stage.cpp sim_mapping.cpp
  DEPS minemap::feasible minemap::sim minemap::cloud minemap::depth TBB::tbb minemap::io spdlog::spdlog nlohmann_json::nlohmann_json)
