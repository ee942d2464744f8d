yubi_add_library(NAME yubi_sim
  SRCS hand.cc motion.cc world.cc synth.cc synthetic_camera.cc checkerboard.cc
  PUBLIC_LINK_LIBS yubi_capture yubi_calibration yubi_util
  PRIVATE_LINK_LIBS opencv_core opencv_imgproc)

# The simulator's hand over long motions: left out of the sanitizer job (its time goes into the
# simulation, a test tool; the other sim tests run there).
yubi_add_test(NAME sim/hand_test SRCS hand_test.cpp LINK_LIBS yubi_sim NOT_SANITIZED)
yubi_add_test(NAME sim/world_test SRCS world_test.cpp LINK_LIBS yubi_sim)
yubi_add_test(NAME sim/synth_test SRCS synth_test.cpp LINK_LIBS yubi_sim)
yubi_add_bench(SRCS render_bench.cpp LINK_LIBS yubi_sim)
yubi_add_test(NAME sim/synthetic_camera_test SRCS synthetic_camera_test.cpp
  LINK_LIBS yubi_sim yubi_camera_conformance)
yubi_add_bench(SRCS acquisition_bench.cpp LINK_LIBS yubi_sim)
