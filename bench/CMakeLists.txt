# Benchmarks arrive with the odometry issue (integration throughput).
add_executable(bench_odometry bench_odometry.cpp)
target_link_libraries(bench_odometry PRIVATE omniloc::odometry mrpt::poses benchmark::benchmark)
target_include_directories(bench_odometry PRIVATE ${PROJECT_SOURCE_DIR}/tests)
omniloc_warnings(bench_odometry)
