minemap_test(slam_tests
  SOURCES pose_optimizer_test.cpp
  DEPS minemap::slam)
