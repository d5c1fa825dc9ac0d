omniloc_module(odometry
  SOURCES src/encoder_decoder.cpp src/kinematics.cpp src/integrator.cpp src/slip.cpp src/odometry.cpp
  PUBLIC_DEPS omniloc::data
  PRIVATE_DEPS fmt::fmt)
