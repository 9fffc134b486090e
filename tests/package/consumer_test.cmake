# CTest: the installed package works for another CMake project, and the install is
# relocatable (docs/python.md "C++ users").
#   cmake -DBUILD=<fizzy build> -DSOURCE=<fizzy source> -DWORK=<scratch> -DGENERATOR=<gen> -P consumer_test.cmake
# 1. cmake --install BUILD --prefix WORK/prefix
# 2. configure examples/cpp against it (find_package(fizzy CONFIG REQUIRED)), build, run
# 3. move the prefix; the installed Python module (when built) still finds its figure
#    scripts in <prefix>/share/fizzy/scripts, and so does the moved `fizzy` command.
cmake_minimum_required(VERSION 3.20)
include(${CMAKE_CURRENT_LIST_DIR}/common.cmake)
require_defined(consumer_test.cmake BUILD SOURCE WORK GENERATOR)

file(REMOVE_RECURSE ${WORK})
run(${CMAKE_COMMAND} --install ${BUILD} --prefix ${WORK}/prefix)
foreach(f include/fizzy/dynamics/design.hpp include/fizzy/controllers/evaluation.hpp
          lib/cmake/fizzy/fizzyConfig.cmake lib/cmake/fizzy/fizzyTargets.cmake
          share/fizzy/scripts/plot_simulation.py bin/fizzy)
  if(NOT EXISTS ${WORK}/prefix/${f})
    message(FATAL_ERROR "not installed: ${f}")
  endif()
endforeach()

run(${CMAKE_COMMAND} -S ${SOURCE}/examples/cpp -B ${WORK}/consumer -G ${GENERATOR}
    -DCMAKE_PREFIX_PATH=${WORK}/prefix -DCMAKE_BUILD_TYPE=Release ${launcher})
run(${CMAKE_COMMAND} --build ${WORK}/consumer)
run_consumer(${WORK}/consumer/fizzy_consumer ${SOURCE})
message(STATUS "consumer: ${out}")

# Relocation: nothing in the install refers to the build or source tree.
file(RENAME ${WORK}/prefix ${WORK}/moved)
run(${WORK}/moved/bin/fizzy --help)
if(EXISTS ${WORK}/moved/lib/python3/dist-packages/fizzy)
  execute_process(COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${WORK}/moved/lib/python3/dist-packages
                          FIZZY_SCRIPTS_DIR=
                          /usr/bin/python3 -c "import fizzy; print(fizzy.__file__); print(fizzy.scripts_dir())"
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0 OR NOT out MATCHES "${WORK}/moved/lib/python3/dist-packages/fizzy/__init__.py\n${WORK}/moved/share/fizzy/scripts")
    message(FATAL_ERROR "installed Python module after the move:\n${out}\n${err}")
  endif()
endif()
file(REMOVE_RECURSE ${WORK})
