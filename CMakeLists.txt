cmake_minimum_required(VERSION 3.20)
project(fizzy VERSION 0.1.0 LANGUAGES CXX)

# Fizzy co-design toolkit: reduced-coordinate rolling-ball dynamics, controllers,
# learning, design optimization and MuJoCo cross-validation. One library per folder.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Every dependency is a Debian package (scripts/install-deps.sh).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS REQUIRED)
find_package(NLopt REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(mujoco REQUIRED)
find_package(Threads REQUIRED)

# OpenBLAS (libopenblas-pthread-dev, Debian's default variant) for the learners' matrix
# products: kernels chosen at run time for the CPU (AVX2/FMA here), about 8x Eigen's
# double products in float. The learning library sets its own thread count to 1 (results
# then do not depend on any thread count; our pools supply the parallelism); this variant
# is safe to call from several threads at once, the serial one is not (tested: concurrent
# sgemm calls on libopenblas0-serial 0.3.21 return wrong products). Looked up in the
# variant's own folders and found there at run time (RUNPATH): the generic libblas.so or
# libopenblas.so.0 may point to another BLAS through Debian's alternatives.
set(_fizzy_openblas_lib /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/openblas-pthread)
find_library(FIZZY_OPENBLAS_LIBRARY NAMES openblas PATHS ${_fizzy_openblas_lib} NO_DEFAULT_PATH)
find_path(FIZZY_OPENBLAS_INCLUDE_DIR cblas.h
  PATHS /usr/include/${CMAKE_LIBRARY_ARCHITECTURE}/openblas-pthread NO_DEFAULT_PATH)
if(NOT FIZZY_OPENBLAS_LIBRARY OR NOT FIZZY_OPENBLAS_INCLUDE_DIR)
  message(FATAL_ERROR "OpenBLAS (pthread variant) not found: install libopenblas-pthread-dev (scripts/install-deps.sh)")
endif()
add_library(fizzy_openblas INTERFACE)
target_include_directories(fizzy_openblas SYSTEM INTERFACE ${FIZZY_OPENBLAS_INCLUDE_DIR})
target_link_libraries(fizzy_openblas INTERFACE ${FIZZY_OPENBLAS_LIBRARY})

# Warnings as an INTERFACE target that every project target links privately.
add_library(fizzy_warnings INTERFACE)
target_compile_options(fizzy_warnings INTERFACE -Wall -Wextra -Wshadow -Wnon-virtual-dtor -Wpedantic)

# Tests and the Python module are on by default only when this is the top-level project,
# so another project can add_subdirectory(fizzy) and get just the libraries and `fizzy`.
if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  set(_fizzy_top_level ON)
else()
  set(_fizzy_top_level OFF)
endif()
option(FIZZY_BUILD_TESTS "Build the Catch2 and pytest suites" ${_fizzy_top_level})
option(FIZZY_BUILD_PYTHON "Build the fizzy Python module (pybind11, /usr/bin/python3)" ${_fizzy_top_level})
# Static libraries that also go into the Python module (a shared object) must be PIC.
if(FIZZY_BUILD_PYTHON)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()

add_subdirectory(common)
add_subdirectory(dynamics)
add_subdirectory(controllers)
add_subdirectory(learning)
add_subdirectory(optimize)
add_subdirectory(validation)
add_subdirectory(bench)
add_subdirectory(experiments)
add_subdirectory(viewer)
add_subdirectory(apps)
if(FIZZY_BUILD_PYTHON)
  add_subdirectory(python)
endif()

# Install rules, the fizzy:: CMake package and the run-time copy of scripts/.
include(cmake/FizzyPackage.cmake)

if(FIZZY_BUILD_TESTS)
  find_package(Catch2 2 REQUIRED)
  enable_testing()
  add_subdirectory(tests)
endif()
