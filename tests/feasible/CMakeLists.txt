minemap_test(feasible_tests
  SOURCES distance_field_test.cpp floor_footprint_test.cpp planner_test.cpp
  DEPS minemap::feasible)
