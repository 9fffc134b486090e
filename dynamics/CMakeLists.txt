# Reduced-coordinate rolling-ball model, integrators, sensors, simulation cases.
add_library(fizzy_dynamics
  design.cpp
  rolling_ball.cpp
  integrator.cpp
  simulation_case.cpp
  hybrid_ball.cpp
)
target_link_libraries(fizzy_dynamics
  PUBLIC fizzy_common Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared
          SUNDIALS::sunnonlinsolfixedpoint_shared SUNDIALS::sunlinsoldense_shared
          SUNDIALS::sunmatrixdense_shared fizzy_warnings)
