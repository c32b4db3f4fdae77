// The container writer (write_container, write_single_level in container_write.cpp): plain data
// below, and free functions over it, a file per stage, run in this order by build_document():
//   write_plan.cpp        the inputs checked; the plan: every rewritten primitive's wedges and
//                         triangles, at the container's level (or the chosen one) and per LOD
//   write_kept.cpp        what of the source document stays: rewritten primitives and empty
//                         animations cleared, replaced accessors retired, unused extensions gone
//   write_buffers.cpp     the one output buffer: every kept view copied, images placed, new views
//                         and accessors appended
//   write_primitives.cpp  the planned wedges into the meshes' primitives (as glTF wants them:
//                         unit normals, normalised weights, 16-bit indices where they fit)
//   write_extension.cpp   the extension's JSON (docs/format.md) and its arrays in views
//   write_lods.cpp        MSFT_lod: a mesh per LOD, and a node per LOD of each instancing node
// No kept object is ever renumbered (an index inside an extension or extras this writer does not
// know must still name the same object): new meshes, nodes, accessors and views are appended.
#pragma once
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <tiny_gltf.h>

#include "pm/container.h"
#include "source_document.h"

namespace pm::writer {

using Value = tinygltf::Value;
using Key = std::pair<int, int>;  // (glTF mesh, primitive)

template <class... Args>
[[noreturn]] void fail(const Args&... parts) {
  std::ostringstream s;
  (s << ... << parts);
  throw Failure(s.str());
}

enum class Mode { kContainer, kSingleLevel };

// What is written, as the caller gave it.
struct WriteInputs {
  const Scene& scene;
  const BuildResult& result;
  Mode mode;
  const std::vector<std::size_t>& levels;  // per domain (kSingleLevel)
  const WriteOptions& options;
  const std::string& output_path;
};

// One glTF primitive as written: its wedges (local ids) and triangles.
struct PrimitiveOut {
  std::vector<glm::vec3> positions, normals;
  std::vector<glm::vec2> uvs;
  int influence_sets = 0;
  std::vector<JointSet> joints;
  std::vector<WeightSet> weights;
  std::vector<uint32_t> indices;
  std::vector<VertexAttribute> attributes;  // those the primitive has, vertex ones and morph deltas
};

// What the rewritten primitives become.
struct WritePlan {
  std::map<Key, PrimitiveOut> out;                    // the container's (every wedge) or the level's
  std::vector<std::map<Key, PrimitiveOut>> lod_out;  // per fraction
  std::vector<float> fractions;                       // options.lods, descending
  std::set<int> touched_meshes;                       // the source meshes of the rewritten primitives
};

// The document being written: the source's copy, changed stage by stage, and the bytes of its one
// buffer.
struct OutputDocument {
  tinygltf::Model model;
  std::vector<unsigned char> bin;
};

// (fraction, source mesh) -> LOD mesh
using LodMeshes = std::map<std::pair<int, int>, int>;

bool ends_with_glb(const std::string& path);

// write_plan.cpp
void check_inputs(const WriteInputs& in);
WritePlan plan_primitives(const WriteInputs& in);

// write_kept.cpp
void erase_extension(tinygltf::Model& m, const std::string& name);
void use_extension(tinygltf::Model& m, const std::string& name);
// What clearing the rewritten primitives left: the accessors they used (candidates to retire)
// and the animations removed for having no channels.
struct Stripped {
  std::vector<bool> replaced;
  std::vector<int> removed_animations;
};
Stripped strip_rewritten(tinygltf::Model& m, const WritePlan& plan);
void retire_replaced_accessors(tinygltf::Model& m, const std::vector<bool>& replaced);
void drop_unused_primitive_extensions(tinygltf::Model& m);
void drop_unused_quantization(tinygltf::Model& m);

// write_buffers.cpp
// With stream_order, the views only images use and those only animations use are left out (and
// returned) for append_views.
struct Deferred {
  std::vector<int> images, animations;
};
Deferred rebuild_buffer(OutputDocument& doc, const SourceDocument& source, bool stream_order = false);
void append_views(OutputDocument& doc, const std::vector<int>& views);
void place_images(OutputDocument& doc, const SourceDocument& source, const std::string& output_path);
// Appends `size` bytes as a new view (4-byte aligned); returns its index.
int add_view(OutputDocument& doc, const void* bytes, std::size_t size, int target);

// Appends `items` as a new accessor in a new view; returns its index.
template <class T>
int add_accessor(OutputDocument& doc, const std::vector<T>& items, int component, int type, int target) {
  tinygltf::Accessor a;
  a.bufferView = add_view(doc, items.data(), items.size() * sizeof(T), target);
  a.componentType = component;
  a.type = type;
  // Flat arrays (4 joints per wedge) hold several values per element.
  a.count = items.size() * sizeof(T) /
            (tinygltf::GetComponentSizeInBytes(uint32_t(component)) * tinygltf::GetNumComponentsInType(uint32_t(type)));
  doc.model.accessors.push_back(std::move(a));
  return int(doc.model.accessors.size() - 1);
}

// write_primitives.cpp
void write_primitives(OutputDocument& doc, const WritePlan& plan, const LodMeshes& lod_mesh, Mode mode);

// write_extension.cpp
void write_extension(OutputDocument& doc, const BuildResult& result, const std::vector<int>& removed_animations);
// Format 3.0: the poses, each domain's primitives (informative: what a head loader leaves out) and
// the stream section's view.
void write_stream_extension(OutputDocument& doc, const BuildResult& result, const std::vector<int>& removed_animations,
                            int bases_view, int splits_view);

// write_lods.cpp
LodMeshes add_lod_meshes(tinygltf::Model& m, const WritePlan& plan);
void add_lod_nodes(tinygltf::Model& m, const WritePlan& plan, const LodMeshes& lod_mesh);

}  // namespace pm::writer
