minemap_test(pipeline_tests SOURCES pose_following_map_test.cpp DEPS minemap::pipeline)
