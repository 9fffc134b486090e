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

# Warnings as an INTERFACE target that every project target links privately.
add_library(fizzy_warnings INTERFACE)
target_compile_options(fizzy_warnings INTERFACE -Wall -Wextra -Wshadow -Wnon-virtual-dtor -Wpedantic)

add_subdirectory(common)
add_subdirectory(dynamics)
add_subdirectory(controllers)
add_subdirectory(learning)
add_subdirectory(optimize)
add_subdirectory(validation)
add_subdirectory(apps)

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  find_package(Catch2 2 REQUIRED)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(bench)
endif()
