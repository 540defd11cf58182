minemap_test(depth_tests SOURCES stereo_test.cpp filters_test.cpp DEPS minemap::depth minemap::io)
