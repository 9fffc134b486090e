# Design optimization: ask/tell CMA-ES, NLopt derivative-free adapter, benchmark functions
# and the resumable design-search run.
add_library(fizzy_optimize
  cmaes.cpp
  benchmarks.cpp
  nlopt_adapter.cpp
  design_search.cpp
  vmc_objective.cpp
)
# The Debian NLopt package installs two configs; find_package(NLopt) resolves to
# cmake/nlopt (target NLopt::nlopt, the C library). nlopt.hpp is a header-only wrapper over
# that C API, so NLopt::nlopt is all the C++ interface needs.
target_link_libraries(fizzy_optimize
  PUBLIC fizzy_common fizzy_dynamics fizzy_controllers Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE NLopt::nlopt fizzy_warnings)
