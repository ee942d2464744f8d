# Integration tests: the yubi command run as a user runs it, and replays of recorded data.
yubi_add_test(NAME tests/synth_cli_test SRCS synth_cli_test.cpp LINK_LIBS yubi_capture)
yubi_add_test(NAME tests/serve_test SRCS serve_test.cpp
  LINK_LIBS yubi_client yubi_tracking yubi_capture PkgConfig::ZMQ nlohmann_json::nlohmann_json)
set_tests_properties(tests/serve_test PROPERTIES TIMEOUT 300)
yubi_add_test(NAME tests/record_cli_test SRCS record_cli_test.cpp LINK_LIBS yubi_capture)
yubi_add_test(NAME tests/corrupt_recording_test SRCS corrupt_recording_test.cpp
  LINK_LIBS yubi_capture yubi_calibration)
yubi_add_test(NAME tests/regions_cli_test SRCS regions_cli_test.cpp LINK_LIBS yubi_server)
yubi_add_test(NAME tests/detect_cli_test SRCS detect_cli_test.cpp LINK_LIBS yubi_util)
yubi_add_test(NAME tests/convert_cli_test SRCS convert_cli_test.cpp LINK_LIBS yubi_util)
yubi_add_test(NAME tests/label_cli_test SRCS label_cli_test.cpp LINK_LIBS yubi_util)
yubi_add_test(NAME tests/subject_cli_test SRCS subject_cli_test.cpp LINK_LIBS yubi_model yubi_tracking)
# GigE Vision over loopback: only ever inside a private network namespace of its own.
if(YUBI_BUILD_TESTS)
  add_executable(test_tests_gige_serve_test gige_serve_test.cpp)
  target_link_libraries(test_tests_gige_serve_test PRIVATE yubi_client yubi_calibration yubi_capture
    nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
  yubi_include_root(test_tests_gige_serve_test PRIVATE tests)
  target_compile_definitions(test_tests_gige_serve_test PRIVATE
    YUBI_SOURCE_DIR="${PROJECT_SOURCE_DIR}" YUBI_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  set_target_properties(test_tests_gige_serve_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME tests/gige_serve_test COMMAND unshare -n sh -c
    "ip link set lo up && exec $<TARGET_FILE:test_tests_gige_serve_test>")
  set_tests_properties(tests/gige_serve_test PROPERTIES TIMEOUT 180)
endif()
# The end-to-end tests run processes and sockets; the sanitizer job runs the unit tests.
set_tests_properties(tests/serve_test tests/gige_serve_test tests/record_cli_test tests/regions_cli_test tests/synth_cli_test
  tests/detect_cli_test tests/convert_cli_test tests/label_cli_test tests/subject_cli_test
  tests/corrupt_recording_test
  PROPERTIES LABELS e2e)
# The reduced marker set live through yubi serve.
yubi_add_test(NAME tests/reduced_serve_test SRCS reduced_serve_test.cpp
  LINK_LIBS yubi_client yubi_capture)
set_tests_properties(tests/reduced_serve_test PROPERTIES LABELS e2e TIMEOUT 120)
# The live viewer in headless Chromium (skipped without it), and its WebSocket under bad input.
yubi_add_test(NAME tests/viewer_e2e_test SRCS viewer_e2e_test.cpp LINK_LIBS yubi_calibration)
set_tests_properties(tests/viewer_e2e_test PROPERTIES LABELS e2e TIMEOUT 180)
# Camera nodes, each in a network namespace of its own joined by a veth link (packet loss with
# nftables, delay through tests/link_relay.py, GigE fake cameras inside a node's namespace): as
# root, and only inside a private network namespace of the test's own.
if(YUBI_BUILD_TESTS)
  add_executable(test_tests_node_serve_test node_serve_test.cpp)
  target_link_libraries(test_tests_node_serve_test PRIVATE yubi_server yubi_client yubi_sim yubi_calibration
    yubi_util PkgConfig::ZMQ nlohmann_json::nlohmann_json GTest::gtest GTest::gtest_main)
  yubi_include_root(test_tests_node_serve_test PRIVATE tests)
  target_compile_definitions(test_tests_node_serve_test PRIVATE
    YUBI_SOURCE_DIR="${PROJECT_SOURCE_DIR}" YUBI_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  set_target_properties(test_tests_node_serve_test PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME tests/node_serve_test COMMAND unshare -n sh -c
    "ip link set lo up && exec $<TARGET_FILE:test_tests_node_serve_test>")
  set_tests_properties(tests/node_serve_test PROPERTIES LABELS e2e TIMEOUT 120)
endif()
