# Benchmarks (`make bench`): speed targets live here, never in timed tests.
function(minemap_bench name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE minemap::cloud minemap::io benchmark::benchmark)
  minemap_target_defaults(${name})
endfunction()

minemap_bench(bench_cloud bench_cloud.cpp)
