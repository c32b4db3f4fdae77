// Reading a glTF 2.0 file (.glb or .gltf) into a Scene.
#pragma once
#include <cstddef>
#include <string>

#include "pm/error.h"
#include "pm/scene.h"

namespace pm {

struct LoadOptions {
  // Refuse inputs whose declared sizes would need more memory than this (bytes).
  std::size_t memory_budget = std::size_t(2) << 30;
};

// Loads every triangle primitive of every mesh instanced by a node. Returns an error naming
// the problem (file, object index, field) for malformed input, for extensionsRequired the
// importer does not support (e.g. KHR_draco_mesh_compression), and for skin data that does not
// fit its skin (joint index past the joint list, wrong inverseBindMatrices count, ...).
Expected<Scene> load_scene(const std::string& path, const LoadOptions& options = {});

// Same, from a file already in memory (used by fuzzers and tests).
Expected<Scene> load_scene_from_memory(const void* data, std::size_t size, const std::string& name,
                                       const LoadOptions& options = {});

}  // namespace pm
