minemap_test(feasible_tests
  SOURCES distance_field_test.cpp floor_footprint_test.cpp planner_test.cpp
  DEPS minemap::feasible)
minemap_test(feasible_course_tests SOURCES course_test.cpp DEPS minemap::pipeline TIMEOUT 600)
