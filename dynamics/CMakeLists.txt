# Reduced-coordinate rolling-ball model, integrators, sensors, simulation cases.
add_library(fizzy_dynamics
  design.cpp
  rolling_ball.cpp
  integrator.cpp
  cvode_handle.cpp
  cvode_vector_avx2.cpp
  lanes.cpp
  lanes_avx2.cpp
  simulation_case.cpp
  hybrid_ball.cpp
  simulator.cpp
)
target_link_libraries(fizzy_dynamics
  PUBLIC fizzy_common Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunnonlinsolfixedpoint_shared SUNDIALS::sunlinsoldense_shared
          SUNDIALS::sunmatrixdense_shared fizzy_warnings)
# The SIMD lanes (dynamics/lanes.hpp): the AVX2 kernel is built for AVX2 in its own file
# and chosen at run time. No FMA anywhere in the right-hand side (-ffp-contract=off, no
# -mfma), so the lanes reproduce the scalar path bit for bit (dynamics/rhs_kernel.hpp).
set_source_files_properties(lanes_avx2.cpp cvode_vector_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-ffp-contract=off")
set_source_files_properties(rolling_ball.cpp lanes.cpp integrator.cpp cvode_handle.cpp hybrid_ball.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
