# The runtime an engine links: the progressive mesh, its validation, the cursor, level selection,
# the model-wide split order, geomorphs and pose evaluation. Standard library + GLM only (no tinygltf).
add_library(runtime
  src/progressive_mesh.cpp
  src/lod_state.cpp
  src/select.cpp
  src/split_order.cpp
  src/geomorph.cpp
  src/skeleton.cpp
)
add_library(skelpm::runtime ALIAS runtime)
set_target_properties(runtime PROPERTIES EXPORT_NAME runtime OUTPUT_NAME skelpm_runtime POSITION_INDEPENDENT_CODE ON)
target_include_directories(runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(runtime PUBLIC glm::glm)
target_compile_options(runtime PRIVATE -Wall -Wextra)
