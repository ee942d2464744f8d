yubi_add_library(NAME yubi_util
  SRCS yaml.cc csv.cc progress.cc thread_pool.cc stats.cc file.cc check.cc
  PUBLIC_LINK_LIBS yaml-cpp Threads::Threads)

yubi_add_test(NAME util/yaml_test SRCS yaml_test.cpp LINK_LIBS yubi_util)
yubi_add_test(NAME util/stats_file_test SRCS stats_file_test.cpp LINK_LIBS yubi_util)
