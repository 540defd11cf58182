minemap_module(depth
  SOURCES stereo_matcher.cpp stereo_depth.cpp filters.cpp depth_metrics.cpp depth_stream.cpp sgm.cpp
  DEPS minemap::calib opencv_core opencv_imgproc opencv_calib3d TBB::tbb)
# The 32-byte vectors of sgm.cpp never cross a call boundary (all inlined into its kernels):
# the vector-ABI note does not apply.
set_source_files_properties(sgm.cpp PROPERTIES COMPILE_OPTIONS -Wno-psabi)
