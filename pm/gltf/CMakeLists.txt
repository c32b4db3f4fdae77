# glTF input/output: the document gate and file access, the importer (with the Draco and meshopt
# decoders), materials and cameras, and the container's writer and reader (TinyGLTF, draco, meshoptimizer: private).
skelpm_library(gltf
  src/document_gate.cpp
  src/file_access.cpp
  src/gltf_import.cpp
  src/scene_head.cpp
  src/import_accessors.cpp
  src/import_references.cpp
  src/import_nodes.cpp
  src/import_skins.cpp
  src/import_primitives.cpp
  src/import_attributes.cpp
  src/import_animations.cpp
  src/decode.cpp
  src/container_write.cpp
  src/write_plan.cpp
  src/write_kept.cpp
  src/write_buffers.cpp
  src/write_primitives.cpp
  src/write_extension.cpp
  src/write_lods.cpp
  src/container_read.cpp
  src/materials.cpp
  src/cameras.cpp
)
target_link_libraries(gltf PUBLIC builder runtime glm::glm PRIVATE TinyGLTF::TinyGLTF draco::draco meshoptimizer::meshoptimizer)
