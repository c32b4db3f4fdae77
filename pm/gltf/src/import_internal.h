// The glTF importer (load_scene in gltf_import.cpp): plain data below, and free functions over
// it, a file per stage, run in this order by import_model():
//   import_references.cpp   indices the container writer copies (cameras, lights, textures, ...)
//   import_nodes.cpp        nodes, their transforms and hierarchy, the scene's roots
//   import_skins.cpp        skins, each primitive's JOINTS_n/WEIGHTS_n, zero-sum weights filled
//   import_primitives.cpp   which node instances each mesh, each primitive's vertices and faces
//   import_attributes.cpp   the carried attributes (TANGENT, COLOR_n, ...) and morph deltas
//   import_animations.cpp   clips: channels, samplers, keys
// Every stage reads accessors through import_accessors.cpp, which checks each index, offset,
// stride and count before it is used (the input is untrusted) and charges what it allocates
// against the memory budget in the ImportContext.
#pragma once
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <set>
#include <utility>
#include <string>
#include <vector>

#include <tiny_gltf.h>

#include "pm/container.h"
#include "pm/error.h"
#include "pm/gltf_import.h"
#include "pm/scene.h"

namespace pm::importer {

[[noreturn]] inline void fail(const std::string& message) { throw Failure(message); }

// Shortest readable form (3e+38, not 300000000000000000000000000000000000000.000000).
std::string num(double v);

// What every stage reads: the document, and what is left of the memory budget.
struct ImportContext {
  const tinygltf::Model& model;
  uint64_t budget_left;
  // load_scene_head (scene_head.cpp): the (mesh, primitive) pairs taken as metadata only (mesh,
  // index, material, skin, node; no vertices, no faces): their accessors are not read, their data
  // having not arrived. Null for load_scene.
  const std::set<std::pair<int, int>>* metadata_only = nullptr;
};

// A GLB or glTF in memory, framing checked, parsed and imported (gltf_import.cpp: load_scene's
// path). `metadata_only` as in ImportContext (null: everything imported); the compressed
// bufferViews those primitives' accessors use are then not decoded.
// `release`, if given, is called once tinygltf has parsed the bytes (its buffers are copies, and
// the bytes are not read again): their owner may free them there, so that a large document is
// not held twice while it is imported.
Expected<Scene> load_document(const unsigned char* data, std::size_t size, const std::string& name,
                              const std::string& base_dir, const LoadOptions& options,
                              const std::set<std::pair<int, int>>* metadata_only,
                              const std::function<void()>& release = {});
// The writer's read-back (container_write.cpp): bytes that the call owns and frees once parsed,
// read as load_scene_from_memory and load_container_from_memory read theirs.
Expected<Scene> load_owned_scene(std::vector<unsigned char> bytes, const std::string& name, const LoadOptions& options);
Expected<Container> load_owned_container(std::vector<unsigned char> bytes, const std::string& name,
                                         const LoadOptions& options);


// Takes `bytes` off the budget, or fails naming `what`.
void charge(ImportContext& ctx, uint64_t bytes, const std::string& what);

// A component type with its normalized flag: the unit of what an attribute may be stored as.
struct Format {
  int component;
  bool normalized;
};

constexpr Format kFloat{TINYGLTF_COMPONENT_TYPE_FLOAT, false};
constexpr Format kByteN{TINYGLTF_COMPONENT_TYPE_BYTE, true};
constexpr Format kUByteN{TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, true};
constexpr Format kShortN{TINYGLTF_COMPONENT_TYPE_SHORT, true};
constexpr Format kUShortN{TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, true};
constexpr Format kUByte{TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, false};
constexpr Format kUShort{TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, false};
constexpr Format kUInt{TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, false};
constexpr Format kByte{TINYGLTF_COMPONENT_TYPE_BYTE, false};
constexpr Format kShort{TINYGLTF_COMPONENT_TYPE_SHORT, false};

// Vertex attribute forms: the core ones plus those KHR_mesh_quantization adds (the dequantising
// scale then sits in the node transform, the inverse bind matrices or KHR_texture_transform).
constexpr std::initializer_list<Format> kPositionFormats = {kFloat, kByte, kByteN, kUByte, kUByteN,
                                                            kShort, kShortN, kUShort, kUShortN};
constexpr std::initializer_list<Format> kNormalFormats = {kFloat, kByteN, kShortN};
constexpr std::initializer_list<Format> kTexcoordFormats = kPositionFormats;

// Components per element of a SCALAR, VECn or MAT4 accessor type (0 for the others).
int type_components(int type);
std::string type_name(int type);

// Reads accessor `index` as `type` in one of `formats`, every element's components in a row,
// applying sparse substitution; float data must be finite. T is float or uint32_t.
template <class T>
std::vector<T> read(ImportContext& ctx, int index, int type, std::initializer_list<Format> formats,
                    const std::string& what);

// The accessor of attribute `name` of `src`, or -1.
int attribute_accessor(const tinygltf::Primitive& src, const std::string& name);

// Attribute `name` of `src` (`label`: the primitive) read as `type`: one element per vertex of
// its `n` (the POSITION count), or a failure.
std::vector<float> read_vertex(ImportContext& ctx, const tinygltf::Primitive& src, const std::string& name, int type,
                               std::initializer_list<Format> formats, const std::string& label, std::size_t n);

// import_references.cpp
void check_references(const tinygltf::Model& m);
// Every accessor fits its bufferView, the ones no stage read too (the writer copies them): run
// after the stages, so that those read are named by what reads them.
void check_unread_accessors(const tinygltf::Model& m);

// import_nodes.cpp
void import_nodes(const tinygltf::Model& m, Scene& scene);
void check_rest_transforms(const Scene& scene);
void import_roots(const tinygltf::Model& m, Scene& scene);

// import_skins.cpp
void import_skins(ImportContext& ctx, Scene& scene);
// JOINTS_0/WEIGHTS_0 .. of `src` into `prim` (its positions read), skinned by `skin` of `node`;
// the attributes read join `carried`. Sets past kMaxInfluenceSets are folded in (each vertex keeps
// its kMaxInfluences largest influences): returns a warning saying so, or "".
std::string import_influences(ImportContext& ctx, const Scene& scene, const tinygltf::Primitive& src, int node,
                              int skin, const std::string& label, Primitive& prim, std::set<std::string>& carried);
// Vertices of primitives first.. (all of `mesh`) whose weights sum to 0 take those of the nearest
// weighted vertex.
void fill_zero_weights(Scene& scene, std::size_t first, int mesh);

// import_primitives.cpp
void import_primitives(ImportContext& ctx, Scene& scene);

// import_attributes.cpp
void import_attributes(ImportContext& ctx, Primitive& prim, const tinygltf::Primitive& src, const std::string& label,
                       std::set<std::string>& carried);

// import_animations.cpp
void import_clips(ImportContext& ctx, Scene& scene);

}  // namespace pm::importer
