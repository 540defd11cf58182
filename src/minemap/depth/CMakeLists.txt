minemap_module(depth
  SOURCES stereo_matcher.cpp stereo_depth.cpp filters.cpp depth_metrics.cpp depth_stream.cpp sgm.cpp
  DEPS minemap::calib opencv_core opencv_imgproc opencv_calib3d TBB::tbb)
# The 32-byte vectors of sgm.cpp never cross a call boundary (all inlined into its kernels):
# the vector-ABI note does not apply.
set_source_files_properties(sgm.cpp PROPERTIES COMPILE_OPTIONS -Wno-psabi)
if(MINEMAP_TSAN)
  # ThreadSanitizer: the matcher's kernels run only inside TBB loop bodies, whose reports the
  # suppressions drop anyway (libtbb is not instrumented), so instrumenting them checks nothing
  # and only costs time. The stream's own threads (depth_stream.cpp) stay checked.
  set_source_files_properties(sgm.cpp PROPERTIES COMPILE_OPTIONS "-Wno-psabi;-fno-sanitize=thread")
endif()
# The filters' kernels select with comparisons (z > 0, |a - b| <= step * min): GCC turns such
# loops into vector code only when it may assume that a float comparison does not trap (Clang's
# default). No result changes: no operation is reordered or contracted.
# Its median kernel's 32-byte vectors never cross a call (as sgm.cpp's).
set_source_files_properties(filters.cpp PROPERTIES COMPILE_OPTIONS "-fno-trapping-math;-Wno-psabi")
