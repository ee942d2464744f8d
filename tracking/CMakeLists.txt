yubi_add_library(NAME yubi_tracking
  SRCS markers_csv.cc c3d_writer.cc
  PUBLIC_LINK_LIBS yubi_capture yubi_calibration yubi_util Eigen3::Eigen)
target_compile_definitions(yubi_tracking PRIVATE YUBI_VERSION="${PROJECT_VERSION}")

yubi_add_test(NAME tracking/markers_csv_test SRCS markers_csv_test.cpp LINK_LIBS yubi_tracking)
yubi_add_test(NAME tracking/c3d_test SRCS c3d_test.cpp LINK_LIBS yubi_tracking)
