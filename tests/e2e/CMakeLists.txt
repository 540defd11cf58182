minemap_test(e2e_cli_tests SOURCES cli_test.cpp bench_cli_test.cpp exit_codes_test.cpp camera_choice_test.cpp sim_force_test.cpp bad_input_matrix_test.cpp slam_map_cli_test.cpp vocab_cli_test.cpp DEPS minemap::io nlohmann_json::nlohmann_json
  HEAVY Cli.DemoRunsAndWritesItsReport Cli.RunRefusesANonEmptyFolderWithoutForce)
add_dependencies(e2e_cli_tests minemap)
