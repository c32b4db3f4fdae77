# The runtime an engine links: the progressive mesh, its validation, the cursor, level selection,
# the model-wide split order and geomorphs. Standard library + GLM only (no tinygltf).
add_library(runtime
  src/progressive_mesh.cpp
  src/lod_state.cpp
  src/select.cpp
  src/split_order.cpp
  src/geomorph.cpp
)
add_library(skelpm::runtime ALIAS runtime)
set_target_properties(runtime PROPERTIES EXPORT_NAME runtime OUTPUT_NAME skelpm_runtime POSITION_INDEPENDENT_CODE ON)
target_include_directories(runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(runtime PUBLIC glm::glm)
target_compile_options(runtime PRIVATE -Wall -Wextra)

# The builder, the glTF importer and the container reader/writer (tinygltf, private).
add_library(pm
  src/document_gate.cpp
  src/file_access.cpp
  src/gltf_import.cpp
  src/decode.cpp
  src/skeleton.cpp
  src/poses.cpp
  src/build.cpp
  src/world_scale.cpp
  src/domain.cpp
  src/wedge_attributes.cpp
  src/quadric.cpp
  src/collapse/collapse.cpp
  src/collapse/edge_cost.cpp
  src/collapse/pose_quadrics.cpp
  src/collapse/legality.cpp
  src/collapse/queue.cpp
  src/collapse/simplify.cpp
  src/collapse/topology.cpp
  src/edge_form.cpp
  src/stream.cpp
  src/container_write.cpp
  src/container_read.cpp
  src/materials.cpp
)
add_library(skelpm::pm ALIAS pm)
set_target_properties(pm PROPERTIES EXPORT_NAME pm POSITION_INDEPENDENT_CODE ON)
target_include_directories(pm PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(pm PUBLIC runtime glm::glm PRIVATE TinyGLTF::TinyGLTF draco::draco meshoptimizer::meshoptimizer)
target_compile_options(pm PRIVATE -Wall -Wextra)

if(PM_BUILD_TOOLS)
  find_package(CLI11 REQUIRED)
  add_executable(pmbuild tools/pmbuild.cpp tools/batch.cpp)
  find_package(nlohmann_json REQUIRED)
  target_link_libraries(pmbuild PRIVATE pm CLI11::CLI11 nlohmann_json::nlohmann_json)
  target_compile_options(pmbuild PRIVATE -Wall -Wextra)
  # Batch mode records it with each output: a new version rebuilds what an older one made.
  target_compile_definitions(pmbuild PRIVATE PM_VERSION="${PROJECT_VERSION}")
endif()
