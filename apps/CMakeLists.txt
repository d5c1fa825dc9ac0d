add_executable(omniloc omniloc.cpp cmd_import.cpp cmd_evaluate.cpp cmd_replay.cpp
  cmd_calibrate.cpp)
target_link_libraries(omniloc PRIVATE omniloc::data omniloc::odometry omniloc::fusion omniloc::controller
  CLI11::CLI11 fmt::fmt spdlog::spdlog)
omniloc_warnings(omniloc)
