# The runtime an engine links: the progressive mesh, its validation, the cursor, level selection,
# the model-wide split order, geomorphs, pose evaluation and the streaming reader and its encoder.
# Standard library + GLM only (no tinygltf).
skelpm_library(runtime
  src/progressive_mesh.cpp
  src/lod_state.cpp
  src/select.cpp
  src/split_order.cpp
  src/geomorph.cpp
  src/skeleton.cpp
  src/stream_reader.cpp
  src/stream_writer.cpp
  src/json_locate.cpp
)
target_link_libraries(runtime PUBLIC glm::glm)
