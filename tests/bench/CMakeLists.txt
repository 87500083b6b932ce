find_package(benchmark REQUIRED)

# liod_add_benchmark(NAME SOURCES ... DEPS ...): a Google Benchmark executable. ctest runs each one
# once as a smoke test (label 'bench'), with a minimal time so it stays quick; run the binary by
# hand for real figures.
function(liod_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;ARGS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark benchmark::benchmark_main)
  liod_configure_target(${name})
  add_test(NAME ${name}_smoke COMMAND ${name} --benchmark_min_time=0.01 ${ARG_ARGS})
  set_tests_properties(${name}_smoke PROPERTIES LABELS bench TIMEOUT 300)
endfunction()
find_package(nanoflann REQUIRED)
liod_add_benchmark(bench_ikd_tree SOURCES bench_ikd_tree.cpp DEPS liod_core liod_runtime liod_sim
                   nanoflann::nanoflann)
liod_add_benchmark(bench_odometry SOURCES bench_odometry.cpp DEPS liod_core liod_runtime liod_sim)
liod_add_benchmark(bench_hesai SOURCES ${PROJECT_SOURCE_DIR}/tests/unit/drivers/hesai/bench_hesai.cpp
                   DEPS liod_drivers_hesai)
liod_add_benchmark(bench_livox SOURCES ${PROJECT_SOURCE_DIR}/tests/unit/drivers/livox/bench_livox.cpp
                   DEPS liod_drivers_livox)
liod_add_benchmark(bench_drivers SOURCES bench_drivers.cpp
                   DEPS liod_drivers_io liod_drivers_ouster liod_drivers_velodyne)
target_compile_definitions(bench_drivers PRIVATE LIOD_REAL_DATA_DIR="${LIOD_REAL_DATA_DIR}")
