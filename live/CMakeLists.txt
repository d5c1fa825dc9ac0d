omniloc_module(live
  SOURCES src/sources.cpp src/live.cpp src/commands.cpp src/robot_loop.cpp
  PUBLIC_DEPS omniloc::data omniloc::fusion omniloc::vision omniloc::odometry omniloc::sim opencv_core
  PRIVATE_DEPS omniloc::controller omniloc::render opencv_imgproc opencv_videoio opencv_highgui fmt::fmt spdlog::spdlog)
