# Benchmarks arrive with the odometry issue (integration throughput).

# controller (issue 7): one control step per allocation vs an SVD peer.
add_executable(bench_controller bench_controller.cpp)
target_link_libraries(bench_controller PRIVATE omniloc::controller benchmark::benchmark_main)
omniloc_warnings(bench_controller)

# fusion (issue 6): calibrating a 10-minute recording vs loading it.
add_executable(bench_fusion bench_fusion.cpp)
target_include_directories(bench_fusion PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_fusion PRIVATE omniloc::fusion benchmark::benchmark_main)
omniloc_warnings(bench_fusion)
add_executable(bench_vision bench_vision.cpp)
target_link_libraries(bench_vision PRIVATE omniloc::vision omniloc::render opencv_imgproc
  opencv_features2d apriltag::apriltag benchmark::benchmark)
omniloc_warnings(bench_vision)
# sim (issue 4): a 48 s scenario with video vs without video and physics alone.
add_executable(bench_sim bench_sim.cpp)
target_link_libraries(bench_sim PRIVATE omniloc::sim benchmark::benchmark_main)
omniloc_warnings(bench_sim)
add_executable(bench_odometry bench_odometry.cpp)
target_link_libraries(bench_odometry PRIVATE omniloc::odometry mrpt::poses benchmark::benchmark)
target_include_directories(bench_odometry PRIVATE ${PROJECT_SOURCE_DIR}/tests)
omniloc_warnings(bench_odometry)

# online estimator (issue 6, fused): per encoder sample and per late camera frame vs a plain EKF.
add_executable(bench_online bench_online.cpp)
target_include_directories(bench_online PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(bench_online PRIVATE omniloc::fusion benchmark::benchmark_main)
omniloc_warnings(bench_online)

# live (issue 9): frame arrival -> pose out vs the tracker alone and the FFV1 decode of the frames.
add_executable(bench_live bench_live.cpp)
target_link_libraries(bench_live PRIVATE omniloc::live omniloc::sim opencv_videoio benchmark::benchmark)
omniloc_warnings(bench_live)
# replay (issue 8): the whole replay vs decoding the video alone.
add_executable(bench_replay bench_replay.cpp)
target_link_libraries(bench_replay PRIVATE omniloc::replay omniloc::sim opencv_videoio spdlog::spdlog benchmark::benchmark
  nlohmann_json::nlohmann_json)
target_compile_definitions(bench_replay PRIVATE OMNILOC_BINARY="$<TARGET_FILE:omniloc>")
add_dependencies(bench_replay omniloc)
omniloc_warnings(bench_replay)
