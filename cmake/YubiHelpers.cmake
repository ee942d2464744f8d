# One folder is one library target, with its tests beside it.
#   yubi_add_library(NAME yubi_x SRCS a.cc b.cc PUBLIC_LINK_LIBS ... PRIVATE_LINK_LIBS ...)
#   yubi_add_test(NAME folder/name SRCS a_test.cpp LINK_LIBS ...)
#   yubi_add_bench(SRCS a_bench.cpp LINK_LIBS ...)   collected into the one binary yubi-bench

set_property(GLOBAL PROPERTY YUBI_BENCH_SRCS "")

# Each folder is its own include root: build/include/<folder>/<folder> links to the folder, and a
# target gets <folder>'s root only by linking <folder>'s library (or by asking for it here). So
# `#include "sim/world.h"` compiles in a target that links yubi_sim, and an upward include (tracking
# including sim) fails to compile.
#   yubi_include_root(TARGET PUBLIC|PRIVATE folder)
function(yubi_include_root target visibility folder)
  set(root ${CMAKE_BINARY_DIR}/include/${folder})
  if(NOT EXISTS ${root}/${folder})
    file(MAKE_DIRECTORY ${root})
    file(CREATE_LINK ${PROJECT_SOURCE_DIR}/${folder} ${root}/${folder} SYMBOLIC)
  endif()
  target_include_directories(${target} ${visibility} ${root})
endfunction()

# The folder of the current CMakeLists.txt, relative to the source root.
function(yubi_current_folder out)
  file(RELATIVE_PATH folder ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  set(${out} ${folder} PARENT_SCOPE)
endfunction()
set_property(GLOBAL PROPERTY YUBI_BENCH_LIBS "")

function(yubi_add_library)
  cmake_parse_arguments(ARG "" "NAME" "SRCS;PUBLIC_LINK_LIBS;PRIVATE_LINK_LIBS" ${ARGN})
  add_library(${ARG_NAME} STATIC ${ARG_SRCS})
  yubi_current_folder(folder)
  yubi_include_root(${ARG_NAME} PUBLIC ${folder})
  target_link_libraries(${ARG_NAME} PUBLIC ${ARG_PUBLIC_LINK_LIBS} PRIVATE ${ARG_PRIVATE_LINK_LIBS})
endfunction()

function(yubi_add_test)
  # NOT_SANITIZED: left out of the sanitizer job (labelled not_sanitized), for a test whose time
  # goes into instrumented test-only code around a library's thin layer.
  cmake_parse_arguments(ARG "NOT_SANITIZED" "NAME" "SRCS;LINK_LIBS;LABELS" ${ARGN})
  if(NOT YUBI_BUILD_TESTS)
    return()
  endif()
  string(REPLACE "/" "_" target "test_${ARG_NAME}")
  add_executable(${target} ${ARG_SRCS})
  target_link_libraries(${target} PRIVATE ${ARG_LINK_LIBS} GTest::gtest GTest::gtest_main)
  # A test sees its own folder (its library's headers, or the integration tests' helpers).
  yubi_current_folder(folder)
  yubi_include_root(${target} PRIVATE ${folder})
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  # A test's own code (assertions, fixtures) is compiled with light optimisation, which takes a
  # fifth less time to compile than -O3; the libraries it tests are built as the build type says.
  if(CMAKE_BUILD_TYPE STREQUAL "Release")
    target_compile_options(${target} PRIVATE -O1)
  endif()
  target_compile_definitions(${target} PRIVATE
      YUBI_SOURCE_DIR="${PROJECT_SOURCE_DIR}" YUBI_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
      YUBI_REALDATA_DIR="${YUBI_REALDATA_DIR}")
  add_test(NAME ${ARG_NAME} COMMAND ${target})
  # Unit tests (not the integration tests under tests/, which run the yubi command): the target
  # unit-tests builds just these, for the sanitizer job.
  if(ARG_NOT_SANITIZED)
    list(APPEND ARG_LABELS not_sanitized)
  elseif(NOT ARG_NAME MATCHES "^tests/")
    set_property(GLOBAL APPEND PROPERTY YUBI_UNIT_TEST_TARGETS ${target})
  endif()
  if(ARG_LABELS)
    set_tests_properties(${ARG_NAME} PROPERTIES LABELS "${ARG_LABELS}")
  endif()
endfunction()

function(yubi_add_bench)
  cmake_parse_arguments(ARG "" "" "SRCS;LINK_LIBS" ${ARGN})
  foreach(src ${ARG_SRCS})
    set_property(GLOBAL APPEND PROPERTY YUBI_BENCH_SRCS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
  endforeach()
  set_property(GLOBAL APPEND PROPERTY YUBI_BENCH_LIBS ${ARG_LINK_LIBS})
endfunction()
