minemap_test(slam_tests
  SOURCES orb_extractor_test.cpp map_store_test.cpp matcher_test.cpp pose_optimizer_test.cpp
          bundle_adjustment_test.cpp relocalization_test.cpp keyframe_index_test.cpp
          mapping_stage_test.cpp triangulation_test.cpp frame_test.cpp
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
# Meant for make test (a few hundred frames, target under 60 s on 2 cores); `heavy`: left out of
# make asan. Still `slow` because it has not been run yet: take `slow` off once
# `ctest -R QuickSimulatedRoadway` in build/ passes within 60 s (docs/hardening.md).
minemap_test(slam_sim_quick_tests
  SOURCES slam_sim_quick_test.cpp
  DEPS minemap::slam minemap::sim minemap::eval
  LABELS slow heavy
  TIMEOUT 300)
