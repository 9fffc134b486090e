# Catch2 v2 tests, one executable per module folder, registered with CTest.
# fizzy_test(name SOURCES ... LIBS ...) registers two CTest entries:
#   <name>       the everyday cases (Catch tag filter "~[slow]"), label "unit"
#   <name>_slow  cases tagged [slow] (end-to-end, long runs), label "slow"
add_library(fizzy_catch_main STATIC catch_main.cpp)
target_link_libraries(fizzy_catch_main PUBLIC Catch2::Catch2)

function(fizzy_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE fizzy_catch_main ${T_LIBS} fizzy_warnings)
  add_test(NAME ${name} COMMAND ${name} "~[slow]")
  set_tests_properties(${name} PROPERTIES LABELS unit)
  add_test(NAME ${name}_slow COMMAND ${name} "[slow]")
  set_tests_properties(${name}_slow PROPERTIES LABELS slow)
endfunction()

# Command-line contract tests run the real `fizzy` binary.
set(FIZZY_EXE $<TARGET_FILE:fizzy>)

fizzy_test(dynamics_tests
  SOURCES dynamics/design_test.cpp dynamics/rolling_ball_test.cpp dynamics/integrator_test.cpp
          dynamics/lanes_test.cpp dynamics/cvode_handle_test.cpp
          dynamics/simulation_case_test.cpp dynamics/cli_test.cpp dynamics/hybrid_ball_test.cpp
          dynamics/small_llt_test.cpp dynamics/contact_model_test.cpp
  LIBS fizzy_dynamics)
target_compile_definitions(dynamics_tests PRIVATE FIZZY_EXE="${FIZZY_EXE}")
add_dependencies(dynamics_tests fizzy)

fizzy_test(validation_tests
  SOURCES validation/mujoco_ball_test.cpp validation/backend_test.cpp validation/studies_test.cpp
  LIBS fizzy_validation)

fizzy_test(controllers_tests
  SOURCES controllers/vmc_test.cpp controllers/goal_task_test.cpp controllers/evaluation_test.cpp
          controllers/trajectories_test.cpp controllers/singularity_test.cpp
          controllers/lanes_test.cpp controllers/constants_test.cpp
  LIBS fizzy_controllers)

fizzy_test(learning_tests
  SOURCES learning/network_test.cpp learning/normalizer_test.cpp learning/ppo_sac_test.cpp
          learning/env_test.cpp learning/policy_train_test.cpp
          learning/design_training_test.cpp learning/design_distribution_test.cpp
          learning/design_env_test.cpp
  LIBS fizzy_learning)

fizzy_test(optimize_tests
  SOURCES optimize/cmaes_test.cpp optimize/benchmarks_test.cpp optimize/nlopt_adapter_test.cpp
          optimize/design_search_test.cpp optimize/vmc_objective_test.cpp optimize/cli_test.cpp
  LIBS fizzy_optimize)
# The CLI cases run the real binary.
target_compile_definitions(optimize_tests PRIVATE FIZZY_EXE="$<TARGET_FILE:fizzy>")
add_dependencies(optimize_tests fizzy)

fizzy_test(apps_tests
  SOURCES apps/evaluate_cli_test.cpp apps/reliability_cli_test.cpp apps/success_cli_test.cpp
          apps/kill_points_test.cpp
  LIBS nlohmann_json::nlohmann_json)
target_compile_definitions(apps_tests PRIVATE FIZZY_EXE="$<TARGET_FILE:fizzy>"
                                              FIZZY_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(apps_tests fizzy)

fizzy_test(common_tests
  SOURCES common/checkpoint_test.cpp common/field_list_test.cpp common/folder_lock_test.cpp
          common/json_reader_test.cpp common/run_clock_test.cpp common/random_test.cpp
          common/parallel_test.cpp common/checks_test.cpp common/io_test.cpp common/csv_test.cpp
  LIBS fizzy_common)

fizzy_test(experiments_tests
  SOURCES experiments/stage_engine_test.cpp experiments/process_test.cpp experiments/report_test.cpp
          experiments/figures_test.cpp
          experiments/rank_stats_test.cpp experiments/job_pool_test.cpp experiments/design_search_run_test.cpp
          experiments/cli_test.cpp experiments/codesign_test.cpp experiments/calibration_test.cpp
          experiments/proxy_fidelity_test.cpp
  LIBS fizzy_experiments)
target_compile_definitions(experiments_tests PRIVATE FIZZY_EXE="$<TARGET_FILE:fizzy>")
if(FIZZY_HAVE_MPI)
  # mpirun runs the real binary on 2 and 3 ranks (openmpi-bin).
  target_compile_definitions(experiments_tests PRIVATE FIZZY_TEST_MPI=1)
endif()
add_dependencies(experiments_tests fizzy)

# The trajectory viewer: reader, page writer, the `fizzy view` contract, and the page
# itself in headless Chromium (browser_test.py: console, pixels, slider read-back).
fizzy_test(viewer_tests
  SOURCES viewer/trajectory_test.cpp viewer/html_writer_test.cpp
  LIBS fizzy_viewer nlohmann_json::nlohmann_json)
target_compile_definitions(viewer_tests PRIVATE FIZZY_EXE="$<TARGET_FILE:fizzy>")
add_dependencies(viewer_tests fizzy)
add_test(NAME viewer_browser
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/browser_test.py --fizzy $<TARGET_FILE:fizzy>)
set_tests_properties(viewer_browser PROPERTIES LABELS unit TIMEOUT 120)
add_test(NAME viewer_animation
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/animation_test.py --fizzy $<TARGET_FILE:fizzy>
          --script ${PROJECT_SOURCE_DIR}/scripts/animate_trajectories.py)
set_tests_properties(viewer_animation PROPERTIES LABELS unit TIMEOUT 120)

# The module include rules of docs/architecture.md (a grep of every #include; no build).
add_test(NAME architecture_include_rules
         COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR} -DWORK=${CMAKE_CURRENT_BINARY_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/architecture/include_rules.cmake)
set_tests_properties(architecture_include_rules PROPERTIES LABELS unit)

# The installed CMake package, used by the tiny consumer in examples/cpp (install, configure,
# build, run, relocate).
add_test(NAME cpp_package_consumer
         COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR} -DSOURCE=${PROJECT_SOURCE_DIR}
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/package_consumer -DGENERATOR=${CMAKE_GENERATOR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/package/consumer_test.cmake)
set_tests_properties(cpp_package_consumer PROPERTIES LABELS unit)
# The same consumer with fizzy as an add_subdirectory() subproject (builds the libraries and
# `fizzy` once more, so slow).
add_test(NAME cpp_subproject_consumer
         COMMAND ${CMAKE_COMMAND} -DSOURCE=${PROJECT_SOURCE_DIR}
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/subproject_consumer -DGENERATOR=${CMAKE_GENERATOR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/package/subproject_test.cmake)
set_tests_properties(cpp_subproject_consumer PROPERTIES LABELS slow TIMEOUT 3000)

# The Python module's pytest suite (tests/python), against this build's module and `fizzy`:
# everyday cases, and the slow ones (marked slow) under the slow label. pytest's exit status
# is the test's: 0 passed; 1 failures; 2-4 interrupted or a usage/internal error; 5 no tests
# collected (a broken selection): all but 0 fail the CTest entry.
if(FIZZY_BUILD_PYTHON)
  set(_pytest /usr/bin/python3 -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  add_test(NAME python_tests COMMAND ${_pytest} -m "not slow")
  add_test(NAME python_tests_slow COMMAND ${_pytest} -m slow)
  set_tests_properties(python_tests python_tests_slow PROPERTIES
    ENVIRONMENT "PYTHONPATH=${FIZZY_PYTHON_PACKAGE_DIR};FIZZY_EXE=$<TARGET_FILE:fizzy>;PYTHONDONTWRITEBYTECODE=1")
  set_tests_properties(python_tests PROPERTIES LABELS unit)
  set_tests_properties(python_tests_slow PROPERTIES LABELS slow)
endif()
