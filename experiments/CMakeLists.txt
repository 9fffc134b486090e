# Experiments above learning/, optimize/ and validation/: the stage engine (cache, resume,
# locks, child processes), the one place that draws figures, report writing and the
# paper's published numbers, and the studies built from them (`fizzy reproduce`).
# Issue 12: the job pool that spreads design evaluations over MPI ranks, the PPO design
# objective, the proxy-fidelity study. MPI is optional: without it (or with FIZZY_MPI=OFF)
# every command runs as one rank.
add_library(fizzy_experiments
  process.cpp
  stage_engine.cpp
  figures.cpp
  report.cpp
  reproduce.cpp
  job_pool.cpp
  jobs.cpp
  design_objectives.cpp
  design_search_run.cpp
  rank_stats.cpp
  proxy_fidelity.cpp
  codesign.cpp
  calibration.cpp
)
target_include_directories(fizzy_experiments PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                    $<INSTALL_INTERFACE:include/fizzy>)
target_link_libraries(fizzy_experiments
  PUBLIC fizzy_common fizzy_dynamics fizzy_optimize fizzy_learning nlohmann_json::nlohmann_json
  PRIVATE fizzy_validation fizzy_warnings)
option(FIZZY_MPI "Distribute design evaluations over MPI ranks when MPI is found" ON)
if(FIZZY_MPI)
  # The C API from C++ (the project enables no C compiler); skip the deprecated C++ bindings.
  set(MPI_CXX_SKIP_MPICXX ON)
  find_package(MPI COMPONENTS CXX)
endif()
if(FIZZY_MPI AND MPI_CXX_FOUND)
  target_link_libraries(fizzy_experiments PRIVATE MPI::MPI_CXX)
  target_compile_definitions(fizzy_experiments PRIVATE FIZZY_HAVE_MPI=1)
  set(FIZZY_HAVE_MPI ON PARENT_SCOPE)
  message(STATUS "fizzy: MPI found; mpirun -n K fizzy optimize|study distributes designs")
else()
  set(FIZZY_HAVE_MPI OFF PARENT_SCOPE)
  message(STATUS "fizzy: building without MPI (every run is one rank)")
endif()
