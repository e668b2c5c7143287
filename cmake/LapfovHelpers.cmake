# lapfov_library(<layer> SOURCES ... DEPS ...)
# Defines target lapfov_<layer> with alias lapfov::<layer>; public headers live in
# include/lapfov/<layer>. Warnings are errors-in-spirit: the tree compiles clean with -Wall -Wextra.
function(lapfov_library layer)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(lapfov_${layer} STATIC ${ARG_SOURCES})
  add_library(lapfov::${layer} ALIAS lapfov_${layer})
  target_include_directories(lapfov_${layer} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>)
  target_link_libraries(lapfov_${layer} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  lapfov_warnings(lapfov_${layer})
endfunction()

function(lapfov_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra)
endfunction()

# lapfov_executable(<name> SOURCES ... DEPS ...)
function(lapfov_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  lapfov_warnings(${name})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endfunction()

# lapfov_test(<name> SOURCES ... DEPS ... LABELS ...)
function(lapfov_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  # Shared fixtures live under tests/ (e.g. tests/common/malloc_guard.hpp).
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  lapfov_warnings(${name})
  target_compile_definitions(${name} PRIVATE
    LAPFOV_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared"
    LAPFOV_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    LAPFOV_BIN_DIR="${PROJECT_BINARY_DIR}/bin")
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  gtest_discover_tests(${name} PROPERTIES LABELS "${ARG_LABELS}" DISCOVERY_TIMEOUT 60)
endfunction()

# Under a sanitizer (-fsanitize in CMAKE_CXX_FLAGS, as scripts/sanitize.sh builds) the
# malloc-guard tests are not built: they replace malloc, as the sanitizer's runtime does.
if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  set(LAPFOV_SANITIZED ON)
endif()

# A test that interposes malloc/operator new for its whole process (tests/common/malloc_guard.hpp):
# an executable of its own, as lapfov_test, not built under a sanitizer.
function(lapfov_malloc_guard_test name)
  if(NOT LAPFOV_SANITIZED)
    lapfov_test(${name} ${ARGN})
  endif()
endfunction()
