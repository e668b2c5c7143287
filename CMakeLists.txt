cmake_minimum_required(VERSION 3.18)
project(lapfov VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LAPFOV_WITH_TORCH "Build the perception layer and its tools (needs LibTorch)" ON)
option(LAPFOV_BUILD_TESTS "Build the GoogleTest suite" ON)
option(LAPFOV_BUILD_BENCH "Build the Google Benchmark harnesses" ON)
option(LAPFOV_BUILD_FUZZ "Build the libFuzzer targets under fuzz/ (clang; scripts/fuzz.sh)" OFF)
option(LAPFOV_WITH_ROS "Build the ROS 1 node and rosbag import where Debian's ROS 1 is found" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(LapfovHelpers)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio highgui)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)

if(LAPFOV_WITH_TORCH)
  # Perception, the runtime, deploy and about half the tests need LibTorch: without it the build
  # stops here rather than quietly building a smaller product (configure with
  # -DLAPFOV_WITH_TORCH=OFF to build the rest on purpose).
  find_package(Torch QUIET)
  if(NOT Torch_FOUND)
    message(FATAL_ERROR "LibTorch not found (Debian: libtorch-dev, installed by "
                        "scripts/install_deps.sh); or configure with -DLAPFOV_WITH_TORCH=OFF")
  endif()
endif()

if(LAPFOV_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "LAPFOV_BUILD_FUZZ needs clang (libFuzzer): configure with "
                        "-DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  # Everything is built with libFuzzer's coverage and ASan/UBSan (any UB aborts); the fuzz
  # targets add libFuzzer's main (fuzz/CMakeLists.txt).
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(src)
add_subdirectory(data_tools)
add_subdirectory(train)
add_subdirectory(deploy)
# The ROS 1 front end (lapfov_ros, import_rosbag): built when Debian's ROS 1 packages are found;
# without them its tests report themselves skipped (tests/ros).
set(Ros1_FOUND FALSE)
set(Ros1_MISSING "the search was disabled")
if(LAPFOV_WITH_ROS)
  find_package(Ros1)
endif()
add_subdirectory(ros)

if(LAPFOV_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()

# The fuzz targets: fuzzers (LAPFOV_BUILD_FUZZ) or, in the test build, their corpus replays.
if(LAPFOV_BUILD_FUZZ OR LAPFOV_BUILD_TESTS)
  add_subdirectory(fuzz)
endif()

if(LAPFOV_BUILD_BENCH)
  find_package(benchmark REQUIRED)  # Debian: libbenchmark-dev (scripts/install_deps.sh)
  add_subdirectory(bench)
endif()
