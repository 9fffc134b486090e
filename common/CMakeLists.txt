# Header-only helpers shared by every module: input errors, strict JSON reading,
# atomic file output, seeded random streams.
add_library(fizzy_common INTERFACE)
target_include_directories(fizzy_common INTERFACE $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                 $<INSTALL_INTERFACE:include/fizzy>)
target_link_libraries(fizzy_common INTERFACE nlohmann_json::nlohmann_json Eigen3::Eigen ${CMAKE_DL_LIBS})
