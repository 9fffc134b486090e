# CTest (slow): the toolkit builds as a CMake subproject of another project
# (docs/python.md "As a subproject"): a parent project add_subdirectory()s the source tree,
# links the example consumer (examples/cpp/main.cpp) against the fizzy:: ALIAS targets, and
# builds it together with the `fizzy` command (which must not need a top-level-only target).
#   cmake -DSOURCE=<fizzy source> -DWORK=<scratch> -DGENERATOR=<gen> -P subproject_test.cmake
cmake_minimum_required(VERSION 3.20)
include(${CMAKE_CURRENT_LIST_DIR}/common.cmake)
require_defined(subproject_test.cmake SOURCE WORK GENERATOR)

file(REMOVE_RECURSE ${WORK})
file(WRITE ${WORK}/parent/CMakeLists.txt "cmake_minimum_required(VERSION 3.20)
project(fizzy_parent LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_subdirectory(${SOURCE} fizzy)
if(TARGET fizzy_tests OR TARGET dynamics_tests)
  message(FATAL_ERROR \"the tests must be off in a subproject\")
endif()
add_executable(fizzy_consumer ${SOURCE}/examples/cpp/main.cpp)
target_link_libraries(fizzy_consumer PRIVATE fizzy::dynamics fizzy::controllers)
")

run(${CMAKE_COMMAND} -S ${WORK}/parent -B ${WORK}/build -G ${GENERATOR} -DCMAKE_BUILD_TYPE=Release ${launcher})
run(${CMAKE_COMMAND} --build ${WORK}/build --target fizzy_consumer fizzy)
run_consumer(${WORK}/build/fizzy_consumer ${SOURCE})
set(exe ${WORK}/build/fizzy/apps/fizzy)  # the subproject's binary folder is "fizzy"
if(NOT EXISTS ${exe})
  message(FATAL_ERROR "the fizzy command was not built in the subproject")
endif()
run(${exe} --help)
message(STATUS "subproject consumer: ${out}")
file(REMOVE_RECURSE ${WORK})
