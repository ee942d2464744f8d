yubi_add_library(NAME yubi_model
  SRCS paper_markers.cc features.cc model.cc fit.cc subject.cc joints.cc
  PUBLIC_LINK_LIBS yubi_tracking yubi_util Eigen3::Eigen nlohmann_json::nlohmann_json)

yubi_add_test(NAME model/features_test SRCS features_test.cpp LINK_LIBS yubi_model)
yubi_add_test(NAME model/model_test SRCS model_test.cpp LINK_LIBS yubi_model)
yubi_add_test(NAME model/fit_test SRCS fit_test.cpp LINK_LIBS yubi_model)
yubi_add_bench(SRCS model_bench.cpp LINK_LIBS yubi_model)
yubi_add_test(NAME model/subject_test SRCS subject_test.cpp LINK_LIBS yubi_model yubi_sim)
yubi_add_test(NAME model/joints_test SRCS joints_test.cpp LINK_LIBS yubi_model)
yubi_add_test(NAME model/live_model_test SRCS live_model_test.cpp LINK_LIBS yubi_model yubi_sim)
