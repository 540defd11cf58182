minemap_test(pipeline_tests SOURCES pose_following_map_test.cpp DEPS minemap::pipeline
  HEAVY PoseFollowingMap.AgreesWith* PoseFollowingMap.Finish* PoseFollowingMap.MovesUnder*
        PoseFollowingMap.Waits*)
# Each of these renders a simulated recording and runs SLAM on it: minutes under ASan.
minemap_test(pipeline_run_tests SOURCES run_test.cpp live_run_test.cpp DEPS minemap::pipeline
  opencv_imgcodecs
  TIMEOUT 900
  HEAVY Run.* FrameSource.* LiveRun.*)
