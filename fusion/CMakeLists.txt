omniloc_module(fusion
  SOURCES src/calibration.cpp
  PUBLIC_DEPS omniloc::odometry omniloc::vision
  PRIVATE_DEPS Ceres::ceres fmt::fmt)
