minemap_module(calib
  SOURCES board.cpp detection.cpp calibration.cpp rectification.cpp report.cpp
  DEPS minemap::io opencv_core opencv_imgproc opencv_calib3d opencv_aruco nlohmann_json::nlohmann_json)
