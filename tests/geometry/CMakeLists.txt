minemap_test(geometry_tests SOURCES rigid3_test.cpp camera_test.cpp umeyama_test.cpp DEPS minemap::geometry)
