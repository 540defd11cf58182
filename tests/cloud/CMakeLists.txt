minemap_test(cloud_tests SOURCES ray_grid_test.cpp rgb_alignment_test.cpp filters_test.cpp DEPS minemap::cloud)
