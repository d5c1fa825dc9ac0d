omniloc_module(vision
  SOURCES src/detector.cpp src/led_pose.cpp src/tracker.cpp
  PUBLIC_DEPS omniloc::data opencv_core
  PRIVATE_DEPS opencv_imgproc)
