minemap_module(pipeline
  SOURCES feasible_stage.cpp sim_mapping.cpp pose_following_map.cpp dense_map.cpp
          frame_source.cpp checkpoint.cpp run.cpp run_session.cpp live_run.cpp run_evaluation.cpp
          run_outputs.cpp run_report_data.cpp
          map_images.cpp integrate_recording.cpp stereo_recording.cpp
  DEPS minemap::feasible minemap::sim minemap::cloud minemap::depth minemap::slam minemap::eval
       minemap::report minemap::occupancy TBB::tbb minemap::io spdlog::spdlog
       nlohmann_json::nlohmann_json)
