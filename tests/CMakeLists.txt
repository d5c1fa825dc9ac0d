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

omniloc_test(test_docs SOURCES docs/test_figures.cpp)
omniloc_test(test_data
  SOURCES data/test_platform.cpp data/test_readers.cpp data/test_metrics.cpp
  LIBS omniloc::data mrpt::poses nlohmann_json::nlohmann_json)
omniloc_test(test_odometry
  SOURCES odometry/test_kinematics.cpp odometry/test_integrator.cpp odometry/test_optiodom_figures.cpp
          odometry/test_travel_model.cpp
  LIBS omniloc::odometry mrpt::poses nlohmann_json::nlohmann_json)
add_dependencies(test_odometry omniloc)

# Every command answers --help.
foreach(cmd "" import "import optiodom" evaluate replay track camera-calib calibrate crossval slipcheck)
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
    vision/test_camera_calib.cpp vision/test_video_reader.cpp vision/test_cramer_rao.cpp
  LIBS omniloc::vision omniloc::render opencv_imgproc opencv_calib3d opencv_imgcodecs opencv_videoio fmt::fmt Ceres::ceres)
add_dependencies(test_vision omniloc)
omniloc_test(test_apriltag
  SOURCES vision/test_apriltag.cpp
  LIBS omniloc::vision omniloc::render opencv_imgproc)
omniloc_test(test_track_command
  SOURCES vision/test_track_command.cpp
  LIBS omniloc::render opencv_videoio)
add_dependencies(test_track_command omniloc)
omniloc_test(test_odometry_robust
  SOURCES odometry/test_slip.cpp odometry/test_robust_real.cpp odometry/test_covariance.cpp odometry/test_fused_pass.cpp
    odometry/test_slip_noise.cpp odometry/test_slip_attribution.cpp odometry/test_twist_solver.cpp
  LIBS omniloc::odometry mrpt::poses fmt::fmt)
add_dependencies(test_odometry_robust omniloc)
# slip intervals on simulated recordings against the simulator's truth (issue 3)
omniloc_test(test_slip_sim
  SOURCES odometry/test_slip_sim.cpp
  LIBS omniloc::sim omniloc::odometry)
omniloc_test(test_sim
  SOURCES sim/test_sim.cpp sim/test_sim_calibration.cpp
  LIBS omniloc::sim omniloc::odometry nlohmann_json::nlohmann_json)
add_dependencies(test_sim omniloc)
add_test(NAME cli.help_sim COMMAND omniloc sim --help)
omniloc_test(test_fusion
  SOURCES fusion/test_calibration.cpp fusion/test_calibration_policy.cpp
  LIBS omniloc::fusion mrpt::poses)
# Held-out calibration on the real OptiOdom sessions (issue 15): the bundled sessions imported
# once (fixture optiodom_sessions), read by test_real_cv.
set(OMNILOC_OPTIODOM_DIR ${CMAKE_CURRENT_BINARY_DIR}/optiodom)
add_test(NAME optiodom.import
  COMMAND ${PROJECT_SOURCE_DIR}/scripts/import-optiodom.sh $<TARGET_FILE:omniloc> ${OMNILOC_OPTIODOM_DIR})
set_tests_properties(optiodom.import PROPERTIES FIXTURES_SETUP optiodom_sessions)
add_executable(test_real_cv fusion/test_real_cv.cpp odometry/test_slip_real.cpp)
target_link_libraries(test_real_cv PRIVATE omniloc::fusion omniloc::live nlohmann_json::nlohmann_json omniloc_test_support GTest::gtest_main)
target_compile_definitions(test_real_cv PRIVATE OMNILOC_OPTIODOM_DIR="${OMNILOC_OPTIODOM_DIR}")
omniloc_warnings(test_real_cv)
add_dependencies(test_real_cv omniloc)
gtest_discover_tests(test_real_cv DISCOVERY_TIMEOUT 60 PROPERTIES FIXTURES_REQUIRED optiodom_sessions TIMEOUT 1200)
omniloc_test(test_sim_video
  SOURCES sim/test_sim_video.cpp
  LIBS omniloc::data omniloc::render opencv_videoio opencv_imgproc mrpt::poses nlohmann_json::nlohmann_json)
add_dependencies(test_sim_video omniloc)
# camera effects on simulated recordings against the Cramer-Rao bound (issue 16)
omniloc_test(test_camera_effects
  SOURCES sim/test_camera_effects.cpp
  LIBS omniloc::sim omniloc::vision omniloc::render opencv_core fmt::fmt)
# issue 16: the AprilTag through sim, track and replay
omniloc_test(test_sim_apriltag
  SOURCES sim/test_sim_apriltag.cpp
  LIBS omniloc::data mrpt::poses nlohmann_json::nlohmann_json)
add_dependencies(test_sim_apriltag omniloc)
# fused trajectory and online estimator (issue 6)
omniloc_test(test_fused
  SOURCES fusion/test_smoother.cpp fusion/test_online_estimator.cpp fusion/test_increments_fold.cpp
  LIBS omniloc::fusion omniloc::controller mrpt::poses)
# issue 6 acceptance on the simulator's `calibration` recording with video (fixture fusion_sim:
# generated once, calibrated once with `omniloc calibrate`, read by the tests)
set(OMNILOC_FUSION_SIM_DIR ${CMAKE_CURRENT_BINARY_DIR}/fusion_sim)
add_test(NAME fusion_sim.generate
  COMMAND omniloc sim --scenario calibration --out ${OMNILOC_FUSION_SIM_DIR}/recording)
add_test(NAME fusion_sim.calibrate
  COMMAND omniloc calibrate ${OMNILOC_FUSION_SIM_DIR}/recording --out ${OMNILOC_FUSION_SIM_DIR}/calib.yaml
          --tracks-out ${OMNILOC_FUSION_SIM_DIR}/tracks)
set_tests_properties(fusion_sim.generate PROPERTIES FIXTURES_SETUP fusion_sim_video)
set_tests_properties(fusion_sim.calibrate PROPERTIES FIXTURES_SETUP fusion_sim FIXTURES_REQUIRED fusion_sim_video)
add_executable(test_calibration_sim fusion/test_calibration_sim.cpp)
target_link_libraries(test_calibration_sim PRIVATE omniloc::fusion nlohmann_json::nlohmann_json omniloc_test_support GTest::gtest_main)
target_compile_definitions(test_calibration_sim PRIVATE OMNILOC_FUSION_SIM_DIR="${OMNILOC_FUSION_SIM_DIR}")
omniloc_warnings(test_calibration_sim)
add_dependencies(test_calibration_sim omniloc)
gtest_discover_tests(test_calibration_sim DISCOVERY_TIMEOUT 60 PROPERTIES FIXTURES_REQUIRED fusion_sim)
# omniloc control: controller closed around the simulated platform (issue 7)
omniloc_test(test_control_sim
  SOURCES sim/test_closed_loop.cpp
  LIBS omniloc::sim)
add_dependencies(test_control_sim omniloc)
add_test(NAME cli.help_control COMMAND omniloc control --help)
# replay pipeline and report (issue 8)
omniloc_test(test_replay
  SOURCES replay/test_replay.cpp replay/test_slip_camera.cpp replay/test_rawlog.cpp replay/test_batch.cpp
  LIBS omniloc::replay mrpt::obs opencv_imgcodecs nlohmann_json::nlohmann_json fmt::fmt)
add_dependencies(test_replay omniloc)
# omniloc live (issue 9)
omniloc_test(test_live
  SOURCES live/test_live.cpp live/test_live_slip.cpp
  LIBS omniloc::live omniloc::sim opencv_videoio)
add_dependencies(test_live omniloc)
omniloc_test(test_robot_loop
  SOURCES live/test_robot_loop.cpp
  LIBS omniloc::live nlohmann_json::nlohmann_json fmt::fmt)
add_dependencies(test_robot_loop omniloc)
add_test(NAME cli.help_live COMMAND omniloc live --help)
find_program(OMNILOC_XVFB_RUN xvfb-run)
if(OMNILOC_XVFB_RUN)
  # The window under a virtual X server: runs a few seconds, writes the overlay screenshot.
  add_test(NAME live.xvfb_window COMMAND ${PROJECT_SOURCE_DIR}/scripts/live-xvfb.sh $<TARGET_FILE:omniloc>
    ${CMAKE_CURRENT_BINARY_DIR}/live-xvfb)
  set_tests_properties(live.xvfb_window PROPERTIES TIMEOUT 120)
endif()
# hardening (issue 10): parser fuzzing, fault injection on full runs
add_subdirectory(fuzz)
omniloc_test(test_faults
  SOURCES faults/test_faults.cpp
  LIBS omniloc::vision mrpt::poses)
add_dependencies(test_faults omniloc)
# Build edges = include edges (issue 17, cmake/build_edges.cmake): every module is checked when it
# is configured; these show that the check fails on a needed link removed, an unused one added or
# a public include linked privately, and passes on the edges as they are.
function(omniloc_edges_test test module public private regex)
  string(REPLACE ";" "|" public "${public}")
  string(REPLACE ";" "|" private "${private}")
  get_property(dir GLOBAL PROPERTY OMNILOC_EDGES_DIR_${module})
  add_test(NAME ${test} COMMAND ${CMAKE_COMMAND} -DNAME=${module} -DDIR=${dir} "-DPUBLIC=${public}"
    "-DPRIVATE=${private}" -P ${PROJECT_SOURCE_DIR}/cmake/check_build_edges.cmake)
  set_tests_properties(${test} PROPERTIES PASS_REGULAR_EXPRESSION "${regex}")
endfunction()
get_property(sim_public GLOBAL PROPERTY OMNILOC_EDGES_PUBLIC_sim)
get_property(sim_private GLOBAL PROPERTY OMNILOC_EDGES_PRIVATE_sim)
omniloc_edges_test(BuildEdges.SimAsConfiguredMatches sim "${sim_public}" "${sim_private}"
  "build edges of sim match its includes")
set(without_fusion ${sim_private})
list(REMOVE_ITEM without_fusion omniloc::fusion)
omniloc_edges_test(BuildEdges.NeededLinkRemovedFails sim "${sim_public}" "${without_fusion}"
  "sim: src/closed_loop.cpp includes omniloc/fusion/ but omniloc::fusion is not in PRIVATE_DEPS")
omniloc_edges_test(BuildEdges.UnusedLinkAddedFails sim "${sim_public}" "${sim_private};omniloc::live"
  "sim: links omniloc::live but no file of sim includes omniloc/live/")
set(data_private ${sim_public})
list(REMOVE_ITEM data_private omniloc::data)
omniloc_edges_test(BuildEdges.PublicIncludeLinkedPrivatelyFails sim "${data_private}" "${sim_private};omniloc::data"
  "sim: include/omniloc/sim/[a-z_]+.h \\(a public header\\) includes omniloc/data/: omniloc::data belongs in PUBLIC_DEPS")
# SE(2) core (issue 17): group properties, Jacobians, double vs Jet, the replaced formulas
omniloc_test(test_se2
  SOURCES core/test_se2.cpp
  LIBS omniloc::core Ceres::ceres mrpt::poses)
