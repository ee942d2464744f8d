# Integration tests: the yubi command run as a user runs it, and replays of recorded data.
yubi_add_test(NAME tests/synth_cli_test SRCS synth_cli_test.cpp LINK_LIBS yubi_capture)
yubi_add_test(NAME tests/serve_test SRCS serve_test.cpp
  LINK_LIBS yubi_client yubi_tracking yubi_capture PkgConfig::ZMQ nlohmann_json::nlohmann_json)
set_tests_properties(tests/serve_test PROPERTIES TIMEOUT 300)
yubi_add_test(NAME tests/record_cli_test SRCS record_cli_test.cpp LINK_LIBS yubi_capture)
