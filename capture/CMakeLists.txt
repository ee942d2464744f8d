yubi_add_library(NAME yubi_capture
  SRCS camera.cc convert.cc video.cc recording.cc regions.cc result_queue.cc acquisition.cc frame_sync.cc
       set_gate.cc
       playback/playback_camera.cc v4l2/v4l2_device.cc v4l2/v4l2_camera.cc aravis/aravis_camera.cc
  PUBLIC_LINK_LIBS yubi_calibration yubi_util
  PRIVATE_LINK_LIBS PkgConfig::LIBAV PkgConfig::LIBV4L2 PkgConfig::ARAVIS PkgConfig::ZSTD
                    opencv_imgcodecs opencv_core)

yubi_add_test(NAME capture/recording_test SRCS recording_test.cpp LINK_LIBS yubi_capture)
yubi_add_test(NAME capture/regions_test SRCS regions_test.cpp LINK_LIBS yubi_capture)
yubi_add_test(NAME capture/frame_sync_test SRCS frame_sync_test.cpp LINK_LIBS yubi_capture)
yubi_add_test(NAME capture/convert_test SRCS convert_test.cpp
  LINK_LIBS yubi_capture opencv_imgcodecs opencv_core)
yubi_add_test(NAME capture/v4l2_camera_test SRCS v4l2/v4l2_camera_test.cpp
  LINK_LIBS yubi_capture yubi_camera_conformance opencv_imgcodecs opencv_core)

# Test doubles (a scripted camera) and the camera conformance suite that every backend's test
# instantiates (an object library, so that its parameterised tests are linked in).
if(YUBI_BUILD_TESTS)
  yubi_add_library(NAME yubi_capture_testing SRCS testing/scripted_camera.cc
    PUBLIC_LINK_LIBS yubi_capture)
  add_library(yubi_camera_conformance OBJECT testing/camera_conformance.cc)
  target_link_libraries(yubi_camera_conformance PUBLIC yubi_capture GTest::gtest)
endif()
# Labelled tsan: the acquisition threads, frame sync and the camera state, also run under
# ThreadSanitizer (target tsan-tests builds just these).
yubi_add_test(NAME capture/camera_conformance_test SRCS camera_conformance_test.cpp
  LINK_LIBS yubi_capture_testing yubi_camera_conformance LABELS tsan)
yubi_add_test(NAME capture/acquisition_test SRCS acquisition_test.cpp
  LINK_LIBS yubi_capture_testing LABELS tsan)
if(YUBI_BUILD_TESTS)
  set_property(TEST capture/frame_sync_test APPEND PROPERTY LABELS tsan)
  add_custom_target(tsan-tests DEPENDS test_capture_camera_conformance_test
    test_capture_acquisition_test test_capture_frame_sync_test)
endif()

# GigE Vision tests talk GVCP/GVSP over loopback: they run only inside a private network namespace
# of their own, so that nothing can reach a real network interface.
if(YUBI_BUILD_TESTS)
  add_executable(test_capture_aravis_camera_test aravis/aravis_camera_test.cpp)
  target_link_libraries(test_capture_aravis_camera_test PRIVATE
    yubi_capture yubi_camera_conformance PkgConfig::ARAVIS GTest::gtest GTest::gtest_main)
  set_target_properties(test_capture_aravis_camera_test PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME capture/aravis_camera_test COMMAND unshare -n sh -c
    "ip link set lo up && exec $<TARGET_FILE:test_capture_aravis_camera_test>")
  set_tests_properties(capture/aravis_camera_test PROPERTIES TIMEOUT 180 LABELS e2e)
endif()
yubi_add_bench(SRCS aravis/aravis_bench.cpp LINK_LIBS yubi_capture PkgConfig::ARAVIS)
yubi_add_bench(SRCS video_bench.cpp LINK_LIBS yubi_capture)
