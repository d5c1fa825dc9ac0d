# omniloc::render: synthetic ceiling-camera frames of the platform's LEDs (tests, simulator).
omniloc_check_build_edges(render "${CMAKE_CURRENT_SOURCE_DIR}" PUBLIC omniloc::data)
add_library(omniloc_render src/camera_render.cpp)
target_include_directories(omniloc_render PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(omniloc_render PUBLIC omniloc::data opencv_core
  PRIVATE opencv_imgproc opencv_calib3d apriltag::apriltag)
omniloc_warnings(omniloc_render)
add_library(omniloc::render ALIAS omniloc_render)
