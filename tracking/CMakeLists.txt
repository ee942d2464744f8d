yubi_add_library(NAME yubi_tracking
  SRCS markers_csv.cc c3d_writer.cc c3d_reader.cc trc.cc qtm_tsv.cc marker_files.cc blob_detector.cc reconstruction.cc evaluation.cc triangulation_baseline.cc frame_tracker.cc
       marker_set.cc marker_set_learn.cc assignment.cc marker_graph.cc label_search.cc
       segment_lengths.cc workspace.cc track_prediction.cc loose_points.cc labeler_options.cc labeler.cc subject_calibration.cc
       offline_labelling.cc recording_observations.cc calibration_input.cc
  PUBLIC_LINK_LIBS yubi_capture yubi_calibration yubi_util Eigen3::Eigen
  PRIVATE_LINK_LIBS opencv_core opencv_imgcodecs opencv_calib3d nlohmann_json::nlohmann_json)
target_compile_definitions(yubi_tracking PRIVATE YUBI_VERSION="${PROJECT_VERSION}")

yubi_add_test(NAME tracking/markers_csv_test SRCS markers_csv_test.cpp LINK_LIBS yubi_tracking)
yubi_add_test(NAME tracking/c3d_test SRCS c3d_test.cpp LINK_LIBS yubi_tracking)
# C3D, TRC and QTM TSV files of other systems (the real ones skip when absent).
yubi_add_test(NAME tracking/c3d_reader_test SRCS c3d_reader_test.cpp LINK_LIBS yubi_tracking)
yubi_add_test(NAME tracking/marker_files_test SRCS marker_files_test.cpp LINK_LIBS yubi_tracking)
# Tests may use the synthetic world (a higher layer) as their source of known answers.
yubi_add_test(NAME tracking/blob_detector_test SRCS blob_detector_test.cpp
  LINK_LIBS yubi_tracking yubi_sim opencv_imgproc)
# Real IR camera frames by others, beside OpenCV's own detectors (skips when the frames are absent).
yubi_add_test(NAME tracking/blob_detector_real_test SRCS blob_detector_real_test.cpp
  LINK_LIBS yubi_tracking opencv_imgproc opencv_imgcodecs opencv_features2d yaml-cpp)
yubi_add_bench(SRCS blob_detector_bench.cpp LINK_LIBS yubi_tracking yubi_sim opencv_imgproc)
yubi_add_test(NAME tracking/reconstruction_test SRCS reconstruction_test.cpp
  LINK_LIBS yubi_tracking yubi_sim)
yubi_add_bench(SRCS reconstruction_bench.cpp LINK_LIBS yubi_tracking yubi_sim)
yubi_add_test(NAME tracking/marker_set_test SRCS marker_set_test.cpp LINK_LIBS yubi_tracking)
# Minutes of simulated hand motion per scenario: left out of the sanitizer job, where the
# labeller's code runs in labeler_parts_test, reduced_set_test and offline_labelling_test.
yubi_add_test(NAME tracking/labeler_test SRCS labeler_test.cpp LINK_LIBS yubi_tracking yubi_sim
  NOT_SANITIZED)
# The labeller's parts (assignment, marker graph, label search, lengths, prediction, loose points).
yubi_add_test(NAME tracking/labeler_parts_test SRCS labeler_parts_test.cpp LINK_LIBS yubi_tracking)
yubi_add_bench(SRCS labeler_bench.cpp LINK_LIBS yubi_tracking yubi_sim)
# Marker sets learnt from labelled captures, and whole captures labelled (the real glove capture
# skips when absent).
yubi_add_test(NAME tracking/offline_labelling_test SRCS offline_labelling_test.cpp
  LINK_LIBS yubi_tracking)
yubi_add_bench(SRCS offline_labelling_bench.cpp LINK_LIBS yubi_tracking)
yubi_add_test(NAME tracking/time_alignment_test SRCS time_alignment_test.cpp
  LINK_LIBS yubi_tracking yubi_sim)
yubi_add_test(NAME tracking/recording_observations_test SRCS recording_observations_test.cpp
  LINK_LIBS yubi_tracking)
yubi_add_test(NAME tracking/workspace_test SRCS workspace_test.cpp LINK_LIBS yubi_tracking)
yubi_add_test(NAME tracking/reduced_set_test SRCS reduced_set_test.cpp
  LINK_LIBS yubi_tracking yubi_sim)
