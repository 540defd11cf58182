minemap_test(io_tests
  SOURCES tum_dataset_test.cpp trajectory_io_test.cpp point_cloud_io_test.cpp camera_config_test.cpp
          atomic_file_test.cpp image_sequence_test.cpp
  DEPS minemap::io)
