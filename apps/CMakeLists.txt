add_executable(omniloc omniloc.cpp cmd_import.cpp cmd_evaluate.cpp cmd_replay.cpp
  cmd_sim.cpp cmd_calibrate.cpp cmd_control.cpp cmd_crossval.cpp calibration_options.cpp
  cmd_slipcheck.cpp slip_flags.cpp tracker_flags.cpp cmd_batch.cpp)
target_sources(omniloc PRIVATE cmd_track.cpp cmd_camera_calib.cpp cmd_live.cpp)
target_link_libraries(omniloc PRIVATE omniloc::data omniloc::odometry omniloc::fusion omniloc::controller omniloc::sim
  CLI11::CLI11 fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json)
target_link_libraries(omniloc PRIVATE omniloc::vision omniloc::replay omniloc::live opencv_imgcodecs)
omniloc_warnings(omniloc)
