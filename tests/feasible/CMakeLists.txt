minemap_test(feasible_tests
  SOURCES distance_field_test.cpp
  DEPS minemap::feasible)
