# Benchmarks arrive with the odometry issue (integration throughput).

# controller (issue 7): one control step per allocation vs an SVD peer.
add_executable(bench_controller bench_controller.cpp)
target_link_libraries(bench_controller PRIVATE omniloc::controller benchmark::benchmark_main)
omniloc_warnings(bench_controller)
