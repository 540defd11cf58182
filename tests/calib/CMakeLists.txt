minemap_test(calib_tests SOURCES board_test.cpp calibration_test.cpp real_photos_test.cpp
             DEPS minemap::calib minemap::io TBB::tbb)
