# libFuzzer harnesses, one per parser (MINEMAP_FUZZ, clang only); `make fuzz` runs them.
set(MINEMAP_FUZZ_HARNESS_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
                               -fno-omit-frame-pointer)

add_custom_target(minemap_fuzzers)

# minemap_fuzzer(<name> DEPS ...) builds fuzz_<name> from <name>_fuzzer.cpp.
function(minemap_fuzzer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  add_executable(fuzz_${name} ${name}_fuzzer.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_DEPS})
  target_compile_options(fuzz_${name} PRIVATE ${MINEMAP_WARNINGS} ${MINEMAP_FUZZ_HARNESS_FLAGS})
  target_link_options(fuzz_${name} PRIVATE ${MINEMAP_FUZZ_HARNESS_FLAGS})
  add_dependencies(minemap_fuzzers fuzz_${name})
endfunction()

minemap_fuzzer(ply DEPS minemap::io)
minemap_fuzzer(pcd DEPS minemap::io)
minemap_fuzzer(tum_list DEPS minemap::io)
minemap_fuzzer(tum_trajectory DEPS minemap::io)
minemap_fuzzer(rig_config DEPS minemap::io)
minemap_fuzzer(vehicle_config DEPS minemap::io)
minemap_fuzzer(png DEPS minemap::io)
minemap_fuzzer(map_file DEPS minemap::occupancy)
minemap_fuzzer(octomap DEPS minemap::occupancy)
minemap_fuzzer(occupancy_grid DEPS minemap::sim)
minemap_fuzzer(esdf_file DEPS minemap::feasible)
minemap_fuzzer(slam_map DEPS minemap::slam)

# Seeds written by the library's own writers (an ordinary program, no fuzzer main).
add_executable(fuzz_make_seeds make_seeds.cpp)
target_link_libraries(fuzz_make_seeds PRIVATE minemap::io minemap::occupancy minemap::sim
                                              minemap::feasible minemap::slam)
minemap_target_defaults(fuzz_make_seeds)
add_dependencies(minemap_fuzzers fuzz_make_seeds)
