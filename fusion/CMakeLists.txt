omniloc_module(fusion
  SOURCES src/calibration.cpp src/calibration_policy.cpp src/online_estimator.cpp src/smoother.cpp src/validation.cpp
  PUBLIC_DEPS omniloc::odometry omniloc::data
  PRIVATE_DEPS omniloc::core Ceres::ceres fmt::fmt)
