# libFuzzer targets: one per parser of outside input, each linking only the library it fuzzes.
# With LAPFOV_BUILD_FUZZ=ON (clang) they are fuzzers, built with the libraries under coverage and
# ASan/UBSan (top-level CMakeLists.txt); scripts/fuzz.sh builds them (target `fuzzers`) and runs
# each. In the normal build each becomes replay_<target> (fuzz/replay_main.cpp) and ctest replays
# its seed corpus fuzz/corpus/<target>/ and the inputs of past findings fuzz/regressions/<target>/.
# fuzz/known_hdf5/ holds inputs that crash inside libhdf5 itself: not replayed (docs/RESULTS.md).
set(LAPFOV_FUZZERS)
function(lapfov_fuzzer target)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  if(LAPFOV_BUILD_FUZZ)
    set(exe fuzz_${target})
    add_executable(${exe} fuzz_${target}.cpp)
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  else()
    set(exe replay_${target})
    add_executable(${exe} fuzz_${target}.cpp replay_main.cpp)
    set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
      list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
    endif()
    add_test(NAME fuzz_replay.${target} COMMAND ${exe} ${inputs})
    set_tests_properties(fuzz_replay.${target} PROPERTIES LABELS unit)
  endif()
  target_link_libraries(${exe} PRIVATE ${ARG_DEPS})
  lapfov_warnings(${exe})
  set_target_properties(${exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  set(LAPFOV_FUZZERS ${LAPFOV_FUZZERS} ${exe} PARENT_SCOPE)
endfunction()

lapfov_fuzzer(sequence_h5 DEPS lapfov::data)
lapfov_fuzzer(heatmap_h5 DEPS lapfov::data)
lapfov_fuzzer(pose_csv DEPS lapfov::data)
lapfov_fuzzer(calibration_yaml DEPS lapfov::data)
lapfov_fuzzer(config_yaml DEPS lapfov::app)
lapfov_fuzzer(ur_state DEPS lapfov::robot)
lapfov_fuzzer(udp_packet DEPS lapfov::robot)

# The model card reader is free of LibTorch (model_card.hpp) but belongs to the perception
# layer, which is not built without it: its one source is compiled here, with only what it
# includes (data/errors.hpp, nlohmann_json).
add_library(lapfov_fuzz_model_card STATIC ${PROJECT_SOURCE_DIR}/src/perception/model_card.cpp)
target_include_directories(lapfov_fuzz_model_card PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(lapfov_fuzz_model_card PUBLIC nlohmann_json::nlohmann_json)
lapfov_fuzzer(model_card DEPS lapfov_fuzz_model_card)

add_custom_target(fuzzers DEPENDS ${LAPFOV_FUZZERS})
