minemap_test(calib_tests SOURCES board_test.cpp calibration_test.cpp real_photos_test.cpp
             DEPS minemap::calib minemap::io TBB::tbb
             HEAVY Calibration.RgbdRecoversTheRgbExtrinsic)
minemap_test(calib_cli_tests SOURCES calib_cli_test.cpp
             DEPS minemap::calib minemap::io TBB::tbb nlohmann_json::nlohmann_json)
add_dependencies(calib_cli_tests minemap)
