minemap_module(io
  SOURCES atomic_file.cpp text_lines.cpp tum_dataset.cpp trajectory_io.cpp ply.cpp pcd.cpp lzf.cpp
          camera_config.cpp config_document.cpp image_io.cpp png_decode.cpp image_sequence.cpp staged_folder.cpp vehicle_config.cpp
  DEPS minemap::geometry opencv_core opencv_imgcodecs opencv_imgproc nlohmann_json::nlohmann_json
       PkgConfig::LIBDEFLATE)
