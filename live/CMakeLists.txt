omniloc_module(live
  SOURCES src/sources.cpp src/live.cpp
  PUBLIC_DEPS omniloc::fusion omniloc::vision omniloc::odometry omniloc::sim opencv_core
  PRIVATE_DEPS omniloc::render opencv_imgproc opencv_videoio opencv_highgui fmt::fmt spdlog::spdlog)
