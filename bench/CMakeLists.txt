# Benchmarks arrive with the odometry issue (integration throughput).
