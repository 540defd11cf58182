minemap_module(geometry
  SOURCES rigid3.cpp camera.cpp umeyama.cpp point_cloud.cpp
  DEPS minemap::core Eigen3::Eigen)
