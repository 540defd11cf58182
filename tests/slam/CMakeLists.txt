minemap_test(slam_tests
  SOURCES orb_extractor_test.cpp map_store_test.cpp matcher_test.cpp pose_optimizer_test.cpp
          bundle_adjustment_test.cpp relocalization_test.cpp keyframe_index_test.cpp
          mapping_stage_test.cpp triangulation_test.cpp frame_test.cpp pose_graph_test.cpp
          vocabulary_file_test.cpp
  DEPS minemap::slam)
minemap_test(slam_e2e_tests
  SOURCES slam_e2e_test.cpp
  DEPS minemap::slam minemap::eval nlohmann_json::nlohmann_json
  TIMEOUT 600
  HEAVY SlamEndToEnd.*)
minemap_test(slam_sim_tests
  SOURCES slam_sim_test.cpp
  DEPS minemap::slam minemap::sim minemap::eval
  LABELS slow
  TIMEOUT 600)
# Not slow: 10 frames of fr1_rpy. Labelled for the ThreadSanitizer suite (make tsan).
minemap_test(slam_threaded_tests
  SOURCES slam_threaded_test.cpp
  DEPS minemap::slam
  LABELS threaded
  TIMEOUT 300)
# In make test: 300 frames, 58 s (40 s of CPU) at load 3.5 on the 2-core box; `heavy` under ASan.
minemap_test(slam_sim_quick_tests
  SOURCES slam_sim_quick_test.cpp
  DEPS minemap::slam minemap::sim minemap::eval
  TIMEOUT 300
  HEAVY QuickSimulatedRoadway.*)
# Loop closing end to end: a 65 m simulated loop (with and without loop closing) and a 60 m
# straight roadway; about 3 minutes on the 2-core box.
minemap_test(slam_loop_tests
  SOURCES loop_closing_test.cpp
  DEPS minemap::slam minemap::sim minemap::eval
  TIMEOUT 900
  HEAVY LoopClosing.*)
# The SLAM map file: round trips, a continued and a localization-only run (80 frames), bad files.
minemap_test(slam_map_file_tests
  SOURCES map_file_test.cpp
  DEPS minemap::slam minemap::sim minemap::eval
  TIMEOUT 300)
