minemap_module(report
  SOURCES figure.cpp
  DEPS minemap::io opencv_imgproc)
