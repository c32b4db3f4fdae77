add_library(pm
  src/gltf_import.cpp
  src/skeleton.cpp
  src/poses.cpp
  src/build.cpp
  src/domain.cpp
  src/quadric.cpp
  src/collapse.cpp
  src/edge_form.cpp
  src/stream.cpp
  src/progressive_mesh.cpp
  src/lod_state.cpp
  src/select.cpp
  src/geomorph.cpp
  src/container_write.cpp
  src/container_read.cpp
)
add_library(skelpm::pm ALIAS pm)
set_target_properties(pm PROPERTIES EXPORT_NAME pm POSITION_INDEPENDENT_CODE ON)
target_include_directories(pm PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(pm PUBLIC glm::glm PRIVATE TinyGLTF::TinyGLTF OpenMeshCore)
target_compile_options(pm PRIVATE -Wall -Wextra)
# OpenMesh's headers use M_PI; Debian's OpenMesh is a shared build.
target_compile_definitions(pm PRIVATE _USE_MATH_DEFINES)

if(PM_BUILD_TOOLS)
  find_package(CLI11 REQUIRED)
  add_executable(pmbuild tools/pmbuild.cpp tools/batch.cpp)
  find_package(nlohmann_json REQUIRED)
  target_link_libraries(pmbuild PRIVATE pm CLI11::CLI11 nlohmann_json::nlohmann_json)
  target_compile_options(pmbuild PRIVATE -Wall -Wextra)
endif()
