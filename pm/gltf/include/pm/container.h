// The .glb container: the input scene with each simplified primitive's vertices holding every PM
// wedge, its indices the finest level, and the SKELPM_progressive_mesh extension (docs/format.md).
#pragma once
#include <string>
#include <vector>

#include "pm/build.h"
#include "pm/error.h"
#include "pm/gltf_import.h"
#include "pm/scene.h"
#include "pm/stream_reader.h"

namespace pm {

constexpr const char* kExtensionName = "SKELPM_progressive_mesh";
// 2.0: errors in world units (1.x: in each domain's mesh units). A 2.x reader also reads 1.x
// files, taking their errors as they are. 2.1: every vertex attribute and morph target in PM
// order, `morph` poses. 2.2: `influenceSets` up to 4 (2.1: up to 2). 2.3: per-split `costs`
// (squared error per triangle, the order of one triangle budget over several domains). Each
// written only where used, else 2.0.
// 3.0: the streamable layout (WriteOptions::streamable): one stream section instead of the
// per-domain arrays, the primitives at their finest level only.
constexpr int kFormatMajor = 3;
constexpr int kFormatMinor = 0;
constexpr int kArraysFormatMajor = 2;  // what write_container writes unless streamable (2.0 .. 2.3)
constexpr int kArraysFormatMinor = 3;
constexpr int kOldestFormatMajor = 1;

struct WriteOptions {
  // Extra discrete levels as fractions of the finest triangle count, written as MSFT_lod chains.
  std::vector<float> lods;
  // Format 3.0, streamable (docs/format.md): the PM primitives hold their finest level only, the
  // progressive mesh is one stream section in the model's split order after the head (skins,
  // animations, the meshes not simplified), images last. Every prefix holds a complete level.
  bool streamable = false;
};

// Writes the container atomically (temporary file in the same folder, then rename): on error no
// file is left at `path`.
Expected<bool> write_container(const Scene& scene, const BuildResult& result, const std::string& path,
                               const WriteOptions& options = {});

// Writes a plain skinned glTF at one level per domain (levels[i] for result.domains[i]): same
// skeleton, skins, clips and materials, no extension needed to view it. Atomic as above.
Expected<bool> write_single_level(const Scene& scene, const BuildResult& result,
                                  const std::vector<std::size_t>& levels, const std::string& path);

struct Container {
  Scene scene;                            // as load_scene() gives it (PM primitives hold all wedges)
  std::vector<ProgressiveMesh> domains;   // validated
  std::vector<PoseSpec> training_poses;
};

// Loads a container written by write_container(). Rejects unknown major versions and every
// out-of-range count or index with an error naming the field.
Expected<Container> load_container(const std::string& path, const LoadOptions& options = {});
Expected<Container> load_container_from_memory(const void* data, std::size_t size, const std::string& name,
                                               const LoadOptions& options = {});

// What a streaming viewer draws: `head` (load_scene_head(): the scene before the PM data arrived)
// with its PM primitives filled from the reader's snapshots, and the domains at the level reached.
// Errors name a stream primitive the head lacks or a skin it does not have.
Expected<Container> stream_container(const Scene& head, const StreamReader& reader);

// True when `scene` (from load_scene()) carries the SKELPM_progressive_mesh extension, sound or not.
bool has_container_extension(const Scene& scene);

// What the tools open (pmview, pmeval's RESULT, pmbuild's input): the file is read once; a file
// that carries the extension must pass the container's validation (its error otherwise); a plain
// glTF gives a Container without domains.
Expected<Container> open_model(const std::string& path, const LoadOptions& options = {});

}  // namespace pm
