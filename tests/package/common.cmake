# Shared by consumer_test.cmake and subproject_test.cmake (cmake -P scripts).

# Every named variable must be given with -D.
function(require_defined script)
  foreach(v ${ARGN})
    if(NOT DEFINED ${v})
      message(FATAL_ERROR "${script} needs -D${v}=...")
    endif()
  endforeach()
endfunction()

# Runs a command; fails the test with its output unless it exits 0. Its stdout is `out`.
function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  set(out "${out}" PARENT_SCOPE)
endfunction()

# ccache, when there, keeps these tests short after their first run.
find_program(CCACHE ccache)
set(launcher)
if(CCACHE)
  set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${CCACHE})
endif()

# Runs the example consumer (examples/cpp/main.cpp) on driven_roll.json and checks what it
# prints; its output is `out`.
function(run_consumer exe source)
  run(${exe} ${source}/examples/driven_roll.json 20)
  if(NOT out MATCHES "simulate: 1001 rows" OR NOT out MATCHES "evaluate: vmc on original, 20 trials: success")
    message(FATAL_ERROR "unexpected consumer output:\n${out}")
  endif()
  set(out "${out}" PARENT_SCOPE)
endfunction()
