yubi_add_library(NAME yubi_calibration
  SRCS camera.cc rig.cc
  PUBLIC_LINK_LIBS yubi_util Eigen3::Eigen Ceres::ceres)

yubi_add_test(NAME calibration/camera_test SRCS camera_test.cpp
  LINK_LIBS yubi_calibration opencv_core opencv_calib3d)
yubi_add_test(NAME calibration/rig_test SRCS rig_test.cpp LINK_LIBS yubi_calibration)
yubi_add_bench(SRCS camera_bench.cpp LINK_LIBS yubi_calibration)
