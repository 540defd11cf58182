minemap_module(slam
  SOURCES orb_extractor.cpp frame.cpp map_store.cpp matcher.cpp pose_optimizer.cpp
          bundle_adjustment.cpp local_mapping.cpp relocalization.cpp tracking.cpp system.cpp
          system_threaded.cpp mapping_stage.cpp vocabulary.cpp keyframe_index.cpp
          triangulation.cpp dust_filter.cpp pose_graph.cpp loop_closing.cpp map_file.cpp
          map_file_codec.cpp map_file_checks.cpp system_persistence.cpp
          vocabulary_training.cpp
  DEPS minemap::geometry minemap::io opencv_core opencv_imgproc opencv_features2d opencv_calib3d opencv_imgcodecs
       TBB::tbb Ceres::ceres spdlog::spdlog)
# The speck test's comparisons vectorise only where GCC may assume that a float comparison does
# not trap (Clang's default; see depth/CMakeLists.txt). No result changes.
set_source_files_properties(dust_filter.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
