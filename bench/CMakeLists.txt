# Benchmarks (`make bench`): speed targets live here, never in timed tests.
# minemap_bench(<name> SOURCES ... DEPS ...)
function(minemap_bench name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  minemap_target_defaults(${name})
endfunction()

minemap_bench(bench_cloud SOURCES bench_cloud.cpp DEPS minemap::cloud minemap::io)
minemap_bench(bench_occupancy SOURCES bench_occupancy.cpp
  DEPS minemap::occupancy minemap::cloud minemap::io nlohmann_json::nlohmann_json)
target_compile_definitions(bench_occupancy PRIVATE MINEMAP_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
minemap_bench(bench_sim SOURCES bench_sim.cpp DEPS minemap::sim)
minemap_bench(bench_depth SOURCES bench_depth.cpp DEPS minemap::depth minemap::sim)
minemap_bench(bench_slam SOURCES bench_slam.cpp DEPS minemap::slam)
target_compile_definitions(bench_slam PRIVATE MINEMAP_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
find_package(dynamicEDT3D REQUIRED)
minemap_bench(bench_feasible SOURCES bench_feasible.cpp
  DEPS minemap::feasible minemap::pipeline ${DYNAMICEDT3D_LIBRARIES})
target_include_directories(bench_feasible SYSTEM PRIVATE ${DYNAMICEDT3D_INCLUDE_DIRS})
target_compile_definitions(bench_feasible PRIVATE MINEMAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
minemap_bench(bench_pipeline SOURCES bench_pipeline.cpp DEPS minemap::pipeline)
target_compile_definitions(bench_pipeline PRIVATE MINEMAP_BENCH_DATA_DIR="${CMAKE_BINARY_DIR}/bench-data")
# The soak (make soak): not a Google Benchmark (run-benchmarks.sh runs bench_* only). Linked with
# LeakSanitizer in builds without another sanitizer: a leak fails the run when it exits.
add_executable(soak_roadway soak_roadway.cpp)
target_link_libraries(soak_roadway PRIVATE minemap::slam minemap::sim minemap::eval
                                           minemap::occupancy minemap::cloud)
minemap_target_defaults(soak_roadway)
if(NOT MINEMAP_ACTIVE_SANITIZER_FLAGS)
  target_link_options(soak_roadway PRIVATE -fsanitize=leak)
endif()
