# Integration tests: the yubi command run as a user runs it, and replays of recorded data.
yubi_add_test(NAME tests/synth_cli_test SRCS synth_cli_test.cpp LINK_LIBS yubi_capture)
