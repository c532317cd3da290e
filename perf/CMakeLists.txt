find_package(benchmark REQUIRED)
add_executable(handtrack_perf bench_rating.cpp)
target_link_libraries(handtrack_perf PRIVATE handtrack_core benchmark::benchmark)
handtrack_warnings(handtrack_perf)
