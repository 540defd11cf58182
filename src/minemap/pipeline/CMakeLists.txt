minemap_module(pipeline
  SOURCES feasible_stage.cpp
  DEPS minemap::feasible minemap::sim minemap::io spdlog::spdlog nlohmann_json::nlohmann_json)
