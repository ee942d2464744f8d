yubi_add_library(NAME yubi_calibration
  SRCS camera.cc rig.cc intrinsics.cc wand.cc ground.cc
  PUBLIC_LINK_LIBS yubi_util Eigen3::Eigen Ceres::ceres
  PRIVATE_LINK_LIBS opencv_core opencv_calib3d opencv_imgproc)
# ChArUco boards where OpenCV's aruco module is present (Debian's libopencv-dev brings it).
if(TARGET opencv_aruco)
  target_link_libraries(yubi_calibration PRIVATE opencv_aruco)
endif()

yubi_add_test(NAME calibration/camera_test SRCS camera_test.cpp
  LINK_LIBS yubi_calibration opencv_core opencv_calib3d)
yubi_add_test(NAME calibration/rig_test SRCS rig_test.cpp LINK_LIBS yubi_calibration)
# Calibration is measured against the synthetic world (a higher layer) rendering what cameras see.
# Intrinsics are OpenCV's work on rendered boards; under the sanitizers the test's time (three
# minutes) would go into instrumented board rendering.
yubi_add_test(NAME calibration/intrinsics_test SRCS intrinsics_test.cpp NOT_SANITIZED
  LINK_LIBS yubi_calibration yubi_sim opencv_core opencv_imgproc)
# Real boards filmed by other people (skipped when the real data is absent): no simulator.
yubi_add_test(NAME calibration/intrinsics_real_test SRCS intrinsics_real_test.cpp
  LINK_LIBS yubi_calibration opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
if(TARGET opencv_aruco AND TARGET test_calibration_intrinsics_real_test)
  target_link_libraries(test_calibration_intrinsics_real_test PRIVATE opencv_aruco)
endif()
yubi_add_test(NAME calibration/wand_test SRCS wand_test.cpp LINK_LIBS yubi_calibration yubi_tracking yubi_sim)
yubi_add_test(NAME calibration/ground_test SRCS ground_test.cpp LINK_LIBS yubi_calibration yubi_tracking yubi_sim)
yubi_add_bench(SRCS camera_bench.cpp LINK_LIBS yubi_calibration)
yubi_add_bench(SRCS wand_bench.cpp LINK_LIBS yubi_calibration yubi_tracking yubi_sim)
