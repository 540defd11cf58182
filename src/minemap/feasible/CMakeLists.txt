minemap_module(feasible
  SOURCES distance_field.cpp
  DEPS minemap::geometry minemap::io minemap::occupancy TBB::tbb)
