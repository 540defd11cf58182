minemap_test(pipeline_tests SOURCES pose_following_map_test.cpp DEPS minemap::pipeline
  HEAVY PoseFollowingMap.AgreesWith* PoseFollowingMap.Finish* PoseFollowingMap.MovesUnder*
        PoseFollowingMap.Waits* PoseFollowingMap.ItsChanges*)
# Each of these renders a simulated recording and runs SLAM on it: minutes under ASan.
minemap_test(pipeline_run_tests SOURCES run_test.cpp live_run_test.cpp DEPS minemap::pipeline
  opencv_imgcodecs
  TIMEOUT 900
  HEAVY Run.* FrameSource.* LiveRun.*)
# --resume after SIGKILL, through the CLI: three runs of a 150-frame roadway per case.
minemap_test(pipeline_resume_tests SOURCES resume_test.cpp DEPS minemap::pipeline
  TIMEOUT 900
  HEAVY RunResume.*)
add_dependencies(pipeline_resume_tests minemap)
