minemap_module(cloud
  SOURCES ray_grid.cpp rgb_alignment.cpp voxel_filter.cpp nearest_neighbors.cpp outlier_filter.cpp
  DEPS minemap::geometry opencv_core TBB::tbb nanoflann::nanoflann)
