minemap_module(report
  SOURCES figure.cpp run_report.cpp
  DEPS minemap::io opencv_imgproc nlohmann_json::nlohmann_json)
