minemap_test(sim_tests SOURCES world_test.cpp render_test.cpp recording_test.cpp scan_test.cpp
  fast_math_test.cpp course_test.cpp shutter_test.cpp
  DEPS minemap::sim
  # 25 s to 5 min each under ASan (Debug, load 11); seconds in Release.
  HEAVY SimRender.* SimRecording.* ScanMode.* SimCourse.* SimShutter.*
        SimWorld.GeneratedRoadwaysCastOntoTheirDistanceZeroLevel)
minemap_test(sim_cli_tests SOURCES sim_cli_test.cpp DEPS minemap::io nlohmann_json::nlohmann_json
  # Recordings through the ASan CLI: past the 300 s limit under ASan (load 11).
  HEAVY SimCli.EveryPresetMakesAShortRecording SimCli.HandheldUnevenDustyWithOccupancy
        SimCli.FeasiblePresetListsTheCourseInTheMetadata
        SimCli.RollingShutterAndDepthDelaySayItInCameraYaml)
add_dependencies(sim_cli_tests minemap)
