# libFuzzer targets: one per parser of outside input, each linking only the library it fuzzes.
# With LAPFOV_BUILD_FUZZ=ON (clang) they are fuzzers, built with the libraries under coverage and
# ASan/UBSan (top-level CMakeLists.txt); scripts/fuzz.sh builds them (target `fuzzers`) and runs
# each. In the normal build each becomes replay_<target> (fuzz/replay_main.cpp) and ctest replays
# its seed corpus fuzz/corpus/<target>/ and the inputs of past findings fuzz/regressions/<target>/.
# fuzz/known_hdf5/ holds inputs that crash inside libhdf5 itself: not replayed (docs/RESULTS.md).
# The `*_h5_objects` targets build the same reader's target on the objects form of h5_objects.hpp
# (SOURCE: the reader's target file, LAPFOV_FUZZ_H5_OBJECTS defined).
set(LAPFOV_FUZZERS)
# The objects form (h5_objects.hpp) uses the data layer's private RAII header over libhdf5.
add_library(lapfov_fuzz_h5_objects INTERFACE)
target_include_directories(lapfov_fuzz_h5_objects INTERFACE ${PROJECT_SOURCE_DIR}/src/data)
target_link_libraries(lapfov_fuzz_h5_objects INTERFACE lapfov::core HDF5::HDF5)
function(lapfov_fuzzer target)
  cmake_parse_arguments(ARG "" "SOURCE" "DEPS;DEFINES" ${ARGN})
  if(NOT ARG_SOURCE)
    set(ARG_SOURCE fuzz_${target}.cpp)
  endif()
  if(LAPFOV_BUILD_FUZZ)
    set(exe fuzz_${target})
    add_executable(${exe} ${ARG_SOURCE})
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  else()
    set(exe replay_${target})
    add_executable(${exe} ${ARG_SOURCE} replay_main.cpp)
    set(inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target})
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
      list(APPEND inputs ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${target})
    endif()
    add_test(NAME fuzz_replay.${target} COMMAND ${exe} ${inputs})
    set_tests_properties(fuzz_replay.${target} PROPERTIES LABELS unit)
  endif()
  target_link_libraries(${exe} PRIVATE ${ARG_DEPS})
  target_compile_definitions(${exe} PRIVATE ${ARG_DEFINES})
  lapfov_warnings(${exe})
  set_target_properties(${exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  set(LAPFOV_FUZZERS ${LAPFOV_FUZZERS} ${exe} PARENT_SCOPE)
endfunction()

lapfov_fuzzer(sequence_h5 DEPS lapfov::data)
lapfov_fuzzer(heatmap_h5 DEPS lapfov::data)
lapfov_fuzzer(sequence_h5_objects SOURCE fuzz_sequence_h5.cpp DEFINES LAPFOV_FUZZ_H5_OBJECTS
  DEPS lapfov::data lapfov_fuzz_h5_objects)
lapfov_fuzzer(heatmap_h5_objects SOURCE fuzz_heatmap_h5.cpp DEFINES LAPFOV_FUZZ_H5_OBJECTS
  DEPS lapfov::data lapfov_fuzz_h5_objects)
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

# The objects form's encoder (the seeds of the `*_h5_objects` targets) and its round trip over
# the HDF5 seeds of the byte-level targets: the project's own files survive encode -> write ->
# encode unchanged.
if(NOT LAPFOV_BUILD_FUZZ)
  add_executable(h5_objects_encode h5_objects_encode.cpp)
  target_link_libraries(h5_objects_encode PRIVATE lapfov_fuzz_h5_objects)
  lapfov_warnings(h5_objects_encode)
  set_target_properties(h5_objects_encode PROPERTIES RUNTIME_OUTPUT_DIRECTORY
    ${PROJECT_BINARY_DIR}/fuzz)
  file(GLOB h5_seeds CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/corpus/sequence_h5/*
    ${CMAKE_CURRENT_SOURCE_DIR}/corpus/heatmap_h5/*)
  add_test(NAME fuzz_h5_objects.RoundTripOfTheSeeds
    COMMAND h5_objects_encode --round-trip ${h5_seeds})
  # The committed objects-form seeds are those files' encodings now.
  set(seed_pairs)
  foreach(h5 ${h5_seeds})
    get_filename_component(kind_dir ${h5} DIRECTORY)
    get_filename_component(kind ${kind_dir} NAME)
    get_filename_component(stem ${h5} NAME_WE)
    list(APPEND seed_pairs ${h5} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${kind}_objects/${stem}.bin)
  endforeach()
  add_test(NAME fuzz_h5_objects.SeedsAreCurrent COMMAND h5_objects_encode --current ${seed_pairs})
  set_tests_properties(fuzz_h5_objects.RoundTripOfTheSeeds fuzz_h5_objects.SeedsAreCurrent
    PROPERTIES LABELS unit)
endif()
