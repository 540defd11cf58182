minemap_test(feasible_tests
  SOURCES distance_field_test.cpp domain_update_test.cpp floor_footprint_test.cpp planner_test.cpp
  DEPS minemap::feasible)
# They share one rendering and mapping of the 55 m feasibility course (the dust test makes its
# own), so they run in one process: 1 minute in Release, about an hour under ASan.
minemap_test(feasible_course_tests SOURCES course_test.cpp DEPS minemap::pipeline TIMEOUT 1200
  HEAVY FeasibleCourse.* HEAVY_IN_ONE_PROCESS FeasibleCourse.AllInOneProcess)
minemap_test(feasible_cli_tests SOURCES feasible_cli_test.cpp
  DEPS minemap::feasible nlohmann_json::nlohmann_json)
add_dependencies(feasible_cli_tests minemap)
target_compile_definitions(feasible_cli_tests PRIVATE MINEMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
