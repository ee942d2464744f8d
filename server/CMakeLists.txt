# The viewer's HTTP and WebSocket server (docs/viewer.md): Debian's libwebsockets-dev.
pkg_check_modules(LWS REQUIRED IMPORTED_TARGET libwebsockets)
yubi_add_library(NAME yubi_server
  SRCS config.cc cameras.cc pipeline.cc recorder.cc frame_source.cc stream_json.cc sinks.cc control.cc
       service.cc viewer.cc
  PUBLIC_LINK_LIBS yubi_model yubi_tracking yubi_sim yubi_capture yubi_calibration yubi_util
  PRIVATE_LINK_LIBS PkgConfig::ZMQ nlohmann_json::nlohmann_json PkgConfig::LWS opencv_imgcodecs
                    opencv_core)

yubi_add_test(NAME server/config_test SRCS config_test.cpp LINK_LIBS yubi_server)
# The stream's messages against docs/protocol.md and the C++ and Python clients.
yubi_add_test(NAME server/stream_json_test SRCS stream_json_test.cpp
  LINK_LIBS yubi_server yubi_client nlohmann_json::nlohmann_json)
yubi_add_test(NAME server/control_test SRCS control_test.cpp
  LINK_LIBS yubi_server PkgConfig::ZMQ nlohmann_json::nlohmann_json)
yubi_add_test(NAME server/pipeline_test SRCS pipeline_test.cpp LINK_LIBS yubi_server)
yubi_add_bench(SRCS service_bench.cpp LINK_LIBS yubi_server)
yubi_add_bench(SRCS overload_bench.cpp LINK_LIBS yubi_server)
yubi_add_bench(SRCS replay_bench.cpp LINK_LIBS yubi_server)
# The viewer's page: its files and three.js (Debian's libjs-three), in the build tree.
set(YUBI_VIEWER_DIR ${CMAKE_BINARY_DIR}/share/yubi/viewer CACHE INTERNAL "the viewer's page")
foreach(f index.html viewer.js viewer.css)
  configure_file(viewer/${f} ${YUBI_VIEWER_DIR}/${f} COPYONLY)
endforeach()
set(three /usr/share/javascript/three)
configure_file(${three}/three.min.js ${YUBI_VIEWER_DIR}/three/three.min.js COPYONLY)
configure_file(${three}/examples/js/controls/OrbitControls.js
  ${YUBI_VIEWER_DIR}/three/OrbitControls.js COPYONLY)
yubi_add_test(NAME server/viewer_test SRCS viewer_test.cpp LINK_LIBS yubi_server)
# Camera nodes: their wire schema (MessagePack, msgpack-c), the node and the session's node source.
target_sources(yubi_server PRIVATE node_wire.cc node.cc)
target_link_libraries(yubi_server PRIVATE PkgConfig::MSGPACK)
yubi_add_test(NAME server/node_test SRCS node_test.cpp LINK_LIBS yubi_server PkgConfig::ZMQ)
# Control reaching a node: a session and a node of synthetic cameras in one process, over loopback.
yubi_add_test(NAME server/node_control_test SRCS node_control_test.cpp
  LINK_LIBS yubi_server PkgConfig::ZMQ LABELS e2e)
yubi_add_bench(SRCS node_bench.cpp LINK_LIBS yubi_server)
