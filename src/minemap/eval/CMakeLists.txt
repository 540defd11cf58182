minemap_module(eval
  SOURCES statistics.cpp trajectory_metrics.cpp map_metrics.cpp
  DEPS minemap::geometry minemap::occupancy)
