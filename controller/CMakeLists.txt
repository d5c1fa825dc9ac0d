omniloc_module(controller
  SOURCES src/pid.cpp src/trajectory.cpp src/position_control.cpp src/allocation.cpp
          src/statics.cpp src/torque_control.cpp src/feedback.cpp src/rate_control.cpp
  PUBLIC_DEPS omniloc::data
  PRIVATE_DEPS fmt::fmt)
