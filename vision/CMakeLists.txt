omniloc_module(vision
  SOURCES src/detector.cpp src/led_pose.cpp src/tracker.cpp src/track_video.cpp src/pose_tracker.cpp src/cramer_rao.cpp src/camera_calib.cpp src/video_reader.cpp
          src/apriltag_tracker.cpp
  PUBLIC_DEPS omniloc::data opencv_core
  PRIVATE_DEPS omniloc::core opencv_imgproc opencv_calib3d opencv_videoio fmt::fmt apriltag::apriltag)
