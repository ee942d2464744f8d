get_property(bench_srcs GLOBAL PROPERTY YUBI_BENCH_SRCS)
get_property(bench_libs GLOBAL PROPERTY YUBI_BENCH_LIBS)
add_executable(yubi-bench ${bench_srcs})
target_link_libraries(yubi-bench PRIVATE ${bench_libs} benchmark::benchmark benchmark::benchmark_main)
target_compile_definitions(yubi-bench PRIVATE YUBI_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  YUBI_REALDATA_DIR="${YUBI_REALDATA_DIR}")
