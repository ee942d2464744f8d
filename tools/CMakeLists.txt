add_executable(yubi yubi/main.cpp yubi/cmd_synth.cc yubi/cmd_fit.cc yubi/cmd_render.cc
  yubi/cmd_record.cc yubi/cmd_track.cc)
target_link_libraries(yubi PRIVATE yubi_server yubi_sim yubi_model
  opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
target_include_directories(yubi PRIVATE ${PROJECT_SOURCE_DIR})
