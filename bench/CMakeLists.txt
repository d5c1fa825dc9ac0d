# Benchmarks arrive with the odometry issue (integration throughput).
find_package(apriltag CONFIG REQUIRED)
add_executable(bench_vision bench_vision.cpp)
target_link_libraries(bench_vision PRIVATE omniloc::vision omniloc::render opencv_imgproc
  opencv_features2d apriltag::apriltag benchmark::benchmark)
omniloc_warnings(bench_vision)
