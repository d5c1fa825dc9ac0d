include(GoogleTest)
add_library(omniloc_test_support INTERFACE)
target_include_directories(omniloc_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(omniloc_test_support INTERFACE
  OMNILOC_SOURCE_DIR="${PROJECT_SOURCE_DIR}" OMNILOC_BINARY="$<TARGET_FILE:omniloc>")

function(omniloc_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} omniloc_test_support GTest::gtest_main)
  omniloc_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

omniloc_test(test_data
  SOURCES data/test_platform.cpp data/test_readers.cpp data/test_metrics.cpp
  LIBS omniloc::data mrpt::poses)
omniloc_test(test_odometry
  SOURCES odometry/test_kinematics.cpp odometry/test_integrator.cpp odometry/test_optiodom_figures.cpp
  LIBS omniloc::odometry mrpt::poses nlohmann_json::nlohmann_json)
add_dependencies(test_odometry omniloc)

# Every command answers --help.
foreach(cmd "" import "import optiodom" evaluate replay track camera-calib calibrate)
  string(REPLACE " " "_" tname "help_${cmd}")
  separate_arguments(args UNIX_COMMAND "${cmd}")
  add_test(NAME cli.${tname} COMMAND omniloc ${args} --help)
endforeach()

# controller (issue 7)
omniloc_test(test_controller
  SOURCES controller/test_pid.cpp controller/test_trajectory.cpp
          controller/test_position_control.cpp controller/test_allocation.cpp
          controller/test_closed_loop.cpp
  LIBS omniloc::controller)
omniloc_test(test_render
  SOURCES render/test_camera_render.cpp
  LIBS omniloc::render opencv_calib3d)
omniloc_test(test_vision
  SOURCES vision/test_detector.cpp vision/test_led_pose.cpp vision/test_tracker.cpp
    vision/test_camera_calib.cpp
  LIBS omniloc::vision omniloc::render opencv_imgproc opencv_calib3d opencv_imgcodecs fmt::fmt Ceres::ceres)
add_dependencies(test_vision omniloc)
omniloc_test(test_track_command
  SOURCES vision/test_track_command.cpp
  LIBS omniloc::render opencv_videoio)
add_dependencies(test_track_command omniloc)
omniloc_test(test_odometry_robust
  SOURCES odometry/test_slip.cpp odometry/test_robust_real.cpp odometry/test_covariance.cpp
  LIBS omniloc::odometry mrpt::poses fmt::fmt)
add_dependencies(test_odometry_robust omniloc)
omniloc_test(test_sim
  SOURCES sim/test_sim.cpp sim/test_sim_calibration.cpp
  LIBS omniloc::sim omniloc::odometry nlohmann_json::nlohmann_json)
add_dependencies(test_sim omniloc)
add_test(NAME cli.help_sim COMMAND omniloc sim --help)
omniloc_test(test_fusion
  SOURCES fusion/test_calibration.cpp
  LIBS omniloc::fusion mrpt::poses)
omniloc_test(test_sim_video
  SOURCES sim/test_sim_video.cpp
  LIBS omniloc::data omniloc::render opencv_videoio opencv_imgproc mrpt::poses nlohmann_json::nlohmann_json)
add_dependencies(test_sim_video omniloc)
# fused trajectory and online estimator (issue 6)
omniloc_test(test_fused
  SOURCES fusion/test_smoother.cpp fusion/test_online_estimator.cpp
  LIBS omniloc::fusion omniloc::controller mrpt::poses)
# replay pipeline and report (issue 8)
omniloc_test(test_replay
  SOURCES replay/test_replay.cpp replay/test_slip_camera.cpp replay/test_rawlog.cpp
  LIBS omniloc::replay mrpt::obs opencv_imgcodecs nlohmann_json::nlohmann_json fmt::fmt)
add_dependencies(test_replay omniloc)
