# libFuzzer targets of every parser of outside input (fuzz/README.md). Built with clang when
# YUBI_FUZZ is on (the preset asan, with the sanitizers): the targets land in build-asan/fuzz/.

# Coverage feedback from the parsers themselves (and the harnesses): the rest of the libraries
# stays uninstrumented, so that unit tests built in the same tree do not pay for it.
set(_yubi_fuzz_instrumented
  util/yaml.cc util/csv.cc
  calibration/rig.cc calibration/camera.cc
  capture/recording.cc
  tracking/markers_csv.cc tracking/marker_set.cc
  tracking/marker_files.cc tracking/c3d_reader.cc tracking/trc.cc tracking/qtm_tsv.cc
  model/model.cc
  sim/hand.cc sim/world.cc
  server/config.cc server/service.cc server/node_wire.cc)
foreach(src ${_yubi_fuzz_instrumented})
  get_filename_component(dir ${src} DIRECTORY)
  set_property(SOURCE ${PROJECT_SOURCE_DIR}/${src} DIRECTORY ${PROJECT_SOURCE_DIR}/${dir}
               APPEND PROPERTY COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
endforeach()

function(yubi_add_fuzzer name src)
  cmake_parse_arguments(ARG "" "" "LINK_LIBS;DEFINITIONS" ${ARGN})
  set(target fuzz_${name})
  add_executable(${target} ${src})
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${target} PRIVATE ${ARG_LINK_LIBS})
  yubi_include_root(${target} PRIVATE fuzz)
  target_compile_definitions(${target} PRIVATE YUBI_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                             ${ARG_DEFINITIONS})
  set_target_properties(${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  # Every seed and every input that once crashed a parser, run once (no fuzzing): part of ctest.
  if(YUBI_BUILD_TESTS)
    set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
      list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    endif()
    add_test(NAME fuzz/${name}_replay COMMAND ${target} -runs=0 ${inputs})
    set_tests_properties(fuzz/${name}_replay PROPERTIES LABELS fuzz)
  endif()
  set_property(GLOBAL APPEND PROPERTY YUBI_FUZZ_TARGET_LIST ${target})
endfunction()

yubi_add_fuzzer(rig yaml_files_fuzz.cc LINK_LIBS yubi_calibration DEFINITIONS YUBI_FUZZ_YAML_KIND=1)
yubi_add_fuzzer(marker_set yaml_files_fuzz.cc LINK_LIBS yubi_tracking
                DEFINITIONS YUBI_FUZZ_YAML_KIND=2)
yubi_add_fuzzer(subject yaml_files_fuzz.cc LINK_LIBS yubi_sim DEFINITIONS YUBI_FUZZ_YAML_KIND=3)
yubi_add_fuzzer(model yaml_files_fuzz.cc LINK_LIBS yubi_model DEFINITIONS YUBI_FUZZ_YAML_KIND=4)
yubi_add_fuzzer(config config_fuzz.cc LINK_LIBS yubi_server)
yubi_add_fuzzer(recording recording_fuzz.cc LINK_LIBS yubi_capture)
yubi_add_fuzzer(markers_csv markers_csv_fuzz.cc LINK_LIBS yubi_tracking)
yubi_add_fuzzer(c3d marker_files_fuzz.cc LINK_LIBS yubi_tracking DEFINITIONS YUBI_FUZZ_MARKER_KIND=1)
yubi_add_fuzzer(trc marker_files_fuzz.cc LINK_LIBS yubi_tracking DEFINITIONS YUBI_FUZZ_MARKER_KIND=2)
yubi_add_fuzzer(qtm_tsv marker_files_fuzz.cc LINK_LIBS yubi_tracking
                DEFINITIONS YUBI_FUZZ_MARKER_KIND=3)
yubi_add_fuzzer(control control_fuzz.cc LINK_LIBS yubi_server nlohmann_json::nlohmann_json)
yubi_add_fuzzer(node_wire node_wire_fuzz.cc LINK_LIBS yubi_server)

get_property(_yubi_fuzzers GLOBAL PROPERTY YUBI_FUZZ_TARGET_LIST)
add_custom_target(fuzz-targets DEPENDS ${_yubi_fuzzers})
