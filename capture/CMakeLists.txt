yubi_add_library(NAME yubi_capture
  SRCS video.cc recording.cc
  PUBLIC_LINK_LIBS yubi_calibration yubi_util
  PRIVATE_LINK_LIBS PkgConfig::LIBAV)

yubi_add_test(NAME capture/recording_test SRCS recording_test.cpp LINK_LIBS yubi_capture)
