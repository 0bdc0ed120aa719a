# studio4d: software of a 4D reconstruction studio (see README.md, docs/).
cmake_minimum_required(VERSION 3.25)
project(studio4d VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(STUDIO4D_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(STUDIO4D_BUILD_TESTS "Build the unit tests" ON)
option(STUDIO4D_BUILD_BENCH "Build the Google Benchmark programs in bench/" ON)
# libFuzzer targets (clang): the "fuzz" preset; see fuzz/CMakeLists.txt.
option(STUDIO4D_FUZZ "Build fuzz/ as libFuzzer binaries instead of ctest replays" OFF)
option(STUDIO4D_BUILD_VIEWER "Build and test the web viewer (viewer/)" ON)
# Seconds a test may run (ctest TIMEOUT). The sanitizer presets raise it:
# under AddressSanitizer at -O1 the pipeline tests run 5-20x slower.
set(STUDIO4D_TEST_TIMEOUT 600 CACHE STRING "Timeout of each test in seconds")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# Dependencies: Debian 12 packages only (scripts/install-deps.sh installs them).
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs calib3d video videoio)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Ceres REQUIRED)
find_package(Threads REQUIRED)
find_package(PNG REQUIRED)  # core decodes PNGs itself, quietly (core/file_io.cc)
if(STUDIO4D_BUILD_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
endif()
if(STUDIO4D_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()

include(cmake/Studio4dHelpers.cmake)

add_subdirectory(src/studio4d)
add_subdirectory(fuzz)
if(STUDIO4D_BUILD_VIEWER)
  add_subdirectory(viewer)
endif()
if(STUDIO4D_BUILD_BENCH)
  add_subdirectory(bench)
endif()
