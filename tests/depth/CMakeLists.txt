minemap_test(depth_tests SOURCES stereo_test.cpp filters_test.cpp DEPS minemap::depth minemap::io
  HEAVY StereoMatcher.MiddleburyAloeFewerBadPixelsThanOpenCvDefaults)
minemap_test(depth_cli_tests SOURCES depth_cli_test.cpp DEPS minemap::io)
add_dependencies(depth_cli_tests minemap)
