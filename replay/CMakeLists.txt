omniloc_module(replay
  SOURCES src/replay.cpp src/report.cpp src/slip_camera.cpp src/rawlog.cpp
  PUBLIC_DEPS omniloc::fusion omniloc::vision omniloc::odometry omniloc::data
  PRIVATE_DEPS mrpt::obs spdlog::spdlog opencv_imgproc opencv_imgcodecs opencv_videoio fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json)
