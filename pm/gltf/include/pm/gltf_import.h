// Reading a glTF 2.0 file (.glb or .gltf) into a Scene.
#pragma once
#include <cstddef>
#include <string>
#include <string_view>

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

// The Scene of a streamable container (format 3.x, docs/format.md) from the first bytes of the
// file: `json` the GLB's JSON chunk, `head` the first `head_size` bytes of its BIN chunk's data
// (up to StreamReader::stream_begin(): every bufferView but the stream, the PM primitives'
// full-detail accessors and the images). The PM primitives (the extension's
// domains[*].primitives[*]) come back as Primitive entries holding their metadata only (mesh,
// index, material, skin, node; no vertices, no indices): their accessors are not read, nor are
// images. Everything else is imported and range-checked as load_scene does (a view of the head
// that reaches past `head_size` is an error). The Scene's document keeps the head as buffer 0.
Expected<Scene> load_scene_head(std::string_view json, const void* head, std::size_t head_size, const std::string& name,
                                const LoadOptions& options = {});

// How many bytes of the BIN chunk load_scene_head needs, from the JSON alone: the end of the last
// bufferView of buffer 0 whose bytes it reads (the skins' inverse bind matrices, the clips' keys,
// the other primitives' accessors, the meshopt views it decodes; not the stream, the images or
// the PM primitives' accessors). A streaming viewer loads the head once that much arrived,
// wherever the layout puts the stream (a part of it may come before the clips, say).
Expected<uint64_t> scene_head_size(std::string_view json);

}  // namespace pm
