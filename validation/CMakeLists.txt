# MuJoCo reference backend (MJCF builder, BallSimulator adapter), backend factory and the
# cross-validation studies behind `fizzy validate`.

# Debian's mujoco::mujoco target lists /usr/include/libqhull_r/ (a build-time dependency
# of MuJoCo itself) in its interface includes, which CMake rejects when that folder is
# absent. Wrap the same library file in a clean interface target instead.
get_target_property(FIZZY_MUJOCO_LIB mujoco::mujoco IMPORTED_LOCATION_NONE)
if(NOT FIZZY_MUJOCO_LIB)
  get_target_property(FIZZY_MUJOCO_LIB mujoco::mujoco LOCATION)
endif()
add_library(fizzy_mujoco INTERFACE)
target_link_libraries(fizzy_mujoco INTERFACE ${FIZZY_MUJOCO_LIB})

add_library(fizzy_validation
  mjcf.cpp
  mujoco_ball.cpp
  backend.cpp
  crossval.cpp
  studies.cpp
)
target_include_directories(fizzy_validation PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                   $<INSTALL_INTERFACE:include/fizzy>)
target_link_libraries(fizzy_validation
  PUBLIC fizzy_dynamics fizzy_controllers fizzy_mujoco
  PRIVATE fizzy_warnings)
