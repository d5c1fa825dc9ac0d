# Benchmarks arrive with the odometry issue (integration throughput).

# controller (issue 7): one control step per allocation vs an SVD peer.
add_executable(bench_controller bench_controller.cpp)
target_link_libraries(bench_controller PRIVATE omniloc::controller benchmark::benchmark_main)
omniloc_warnings(bench_controller)

# sim (issue 4): a 48 s scenario with video vs without video and physics alone.
add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE omniloc::sim benchmark::benchmark_main)
omniloc_warnings(bench_sim)
