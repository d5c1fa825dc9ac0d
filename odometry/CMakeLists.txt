omniloc_module(odometry
  SOURCES src/encoder_decoder.cpp src/kinematics.cpp src/integrator.cpp src/slip.cpp src/slip_noise.cpp src/robust_fit.cpp
    src/slip_reference.cpp src/odometry.cpp src/travel_model.cpp src/twist_solver.cpp
    src/slip_window.cpp
  PUBLIC_DEPS omniloc::core omniloc::data
  PRIVATE_DEPS fmt::fmt)
# No FMA contraction: the x86-64-v3 clone of fusedOdometry (odometry.cpp) must round exactly as
# the baseline code it is checked against (robustOdometry, bit-identical results).
target_compile_options(omniloc_odometry PRIVATE -ffp-contract=off)
