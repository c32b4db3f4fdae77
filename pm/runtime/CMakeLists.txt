# The runtime an engine links: the progressive mesh, its validation, the cursor, level selection,
# the model-wide split order, geomorphs and pose evaluation. Standard library + GLM only (no tinygltf).
skelpm_library(runtime
  src/progressive_mesh.cpp
  src/lod_state.cpp
  src/select.cpp
  src/split_order.cpp
  src/geomorph.cpp
  src/skeleton.cpp
)
target_link_libraries(runtime PUBLIC glm::glm)
