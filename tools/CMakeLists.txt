add_executable(yubi yubi/main.cpp yubi/cmd_serve.cc yubi/cmd_synth.cc yubi/cmd_fit.cc yubi/cmd_calibrate.cc yubi/cmd_subject.cc
  yubi/cmd_render.cc yubi/cmd_record.cc yubi/cmd_track.cc yubi/cmd_convert.cc yubi/cmd_detect.cc
  yubi/cmd_label.cc)
target_link_libraries(yubi PRIVATE yubi_server yubi_sim yubi_model yubi_client
  opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
yubi_include_root(yubi PRIVATE tools)
# `yubi serve` without --config runs the demo: the config installed beside the sources.
target_compile_definitions(yubi PRIVATE YUBI_DEFAULT_CONFIG="${PROJECT_SOURCE_DIR}/configs/demo.yaml")
# The viewer's page, copied into the build tree by server/.
target_compile_definitions(yubi PRIVATE YUBI_VIEWER_DIR="${YUBI_VIEWER_DIR}")
# `yubi node`: a camera node (docs/nodes.md).
target_sources(yubi PRIVATE yubi/cmd_node.cc)
