minemap_module(depth
  SOURCES stereo_matcher.cpp stereo_depth.cpp filters.cpp depth_metrics.cpp depth_stream.cpp
  DEPS minemap::calib opencv_core opencv_imgproc opencv_calib3d TBB::tbb)
