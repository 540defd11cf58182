minemap_test(io_tests
  SOURCES tum_dataset_test.cpp trajectory_io_test.cpp point_cloud_io_test.cpp camera_config_test.cpp
          atomic_file_test.cpp image_sequence_test.cpp config_document_test.cpp
          png_decode_test.cpp
  DEPS minemap::io)
# The inputs the fuzz harnesses crashed on (tests/data/fuzz-regressions), fed as fuzz/ feeds them.
minemap_test(fuzz_regression_tests
  SOURCES fuzz_regression_test.cpp
  DEPS minemap::io minemap::occupancy minemap::sim minemap::feasible)
target_include_directories(fuzz_regression_tests PRIVATE ${PROJECT_SOURCE_DIR}/fuzz)
target_compile_definitions(fuzz_regression_tests PRIVATE MINEMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
