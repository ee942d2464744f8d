yubi_add_library(NAME yubi_capture
  SRCS camera.cc video.cc recording.cc result_queue.cc acquisition.cc frame_sync.cc
       playback/playback_camera.cc
  PUBLIC_LINK_LIBS yubi_calibration yubi_util
  PRIVATE_LINK_LIBS PkgConfig::LIBAV)

yubi_add_test(NAME capture/recording_test SRCS recording_test.cpp LINK_LIBS yubi_capture)
yubi_add_test(NAME capture/frame_sync_test SRCS frame_sync_test.cpp LINK_LIBS yubi_capture)
