// Meshes into Scene primitives: which node instances each mesh (the first one; a skinned
// instance wins over an unskinned one), then each primitive's positions, normals, first uvs,
// influences (import_skins.cpp), other attributes (import_attributes.cpp) and triangles.
#include <cmath>
#include <cstring>

#include "import_internal.h"

namespace pm::importer {
namespace {

// How the nodes instance one mesh.
struct MeshInstances {
  int first_node = -1, first_skinned = -1;
  std::set<int> skins;
  std::vector<int> moved_skinned;  // skinning nodes with a transform of their own
};

// One pass over the nodes (not one per mesh: 20k meshes x 200k nodes must not take seconds).
std::vector<MeshInstances> mesh_instances(const Scene& scene, size_t meshes) {
  std::vector<MeshInstances> out(meshes);
  for (size_t i = 0; i < scene.nodes.size(); ++i) {
    const Node& n = scene.nodes[i];
    if (n.mesh < 0) continue;
    MeshInstances& mesh = out[size_t(n.mesh)];
    if (mesh.first_node < 0) mesh.first_node = int(i);
    if (n.skin >= 0) {
      if (mesh.first_skinned < 0) mesh.first_skinned = int(i);
      mesh.skins.insert(n.skin);
      const bool moved = n.has_matrix ? n.matrix != glm::mat4(1.0f)
                                      : n.translation != glm::vec3(0.0f) || n.scale != glm::vec3(1.0f) ||
                                            n.rotation != glm::quat(1.0f, 0.0f, 0.0f, 0.0f);
      if (moved) mesh.moved_skinned.push_back(int(i));
    }
  }
  return out;
}

// POSITION of `src`, every coordinate checked to be usable.
std::vector<float> read_positions(ImportContext& ctx, const tinygltf::Primitive& src, const std::string& label) {
  const int accessor = attribute_accessor(src, "POSITION");
  const std::vector<float> pos = read<float>(ctx, accessor, TINYGLTF_TYPE_VEC3, kPositionFormats, label + " POSITION");
  // Beyond this, squared lengths and quadrics overflow floats: such a mesh has no usable shape.
  constexpr float kMaxCoordinate = 1e18f;
  for (size_t k = 0; k < pos.size(); ++k)
    if (std::abs(pos[k]) > kMaxCoordinate)
      fail("accessor " + std::to_string(accessor) + " (" + label + " POSITION): coordinate " + num(pos[k]) +
           " at element " + std::to_string(k / 3) + " is beyond +-1e18");
  return pos;
}

// POSITION, NORMAL and TEXCOORD_0 of `src` into `prim`.
void read_base_vertices(ImportContext& ctx, const tinygltf::Primitive& src, const std::string& label, Primitive& prim) {
  const std::vector<float> pos = read_positions(ctx, src, label);
  const size_t n = pos.size() / 3;
  charge(ctx, n * (sizeof(glm::vec3) * 2 + sizeof(glm::vec2)), label + " vertices");
  prim.positions.resize(n);
  if (n != 0) std::memcpy(prim.positions.data(), pos.data(), n * sizeof(glm::vec3));
  if (attribute_accessor(src, "NORMAL") >= 0) {
    const std::vector<float> v = read_vertex(ctx, src, "NORMAL", TINYGLTF_TYPE_VEC3, kNormalFormats, label, n);
    prim.normals.resize(n);
    if (n != 0) std::memcpy(prim.normals.data(), v.data(), n * sizeof(glm::vec3));
  }
  if (attribute_accessor(src, "TEXCOORD_0") >= 0) {
    const std::vector<float> v = read_vertex(ctx, src, "TEXCOORD_0", TINYGLTF_TYPE_VEC2, kTexcoordFormats, label, n);
    prim.uvs.resize(n);
    if (n != 0) std::memcpy(prim.uvs.data(), v.data(), n * sizeof(glm::vec2));
  }
}

// The indices of `src`, each checked to name one of its `n` vertices (0..n-1 without indices).
std::vector<uint32_t> read_corners(ImportContext& ctx, const tinygltf::Primitive& src, size_t n,
                                   const std::string& label) {
  std::vector<uint32_t> corners;
  if (src.indices >= 0) {
    corners = read<uint32_t>(ctx, src.indices, TINYGLTF_TYPE_SCALAR, {kUByte, kUShort, kUInt}, label + " indices");
    for (size_t k = 0; k < corners.size(); ++k)
      if (corners[k] >= n)
        fail("accessor " + std::to_string(src.indices) + " (" + label + " indices): index " +
             std::to_string(corners[k]) + " at " + std::to_string(k) + " is past the vertex count " + std::to_string(n));
  } else {
    charge(ctx, n * sizeof(uint32_t), label + " indices");
    corners.resize(n);
    for (size_t k = 0; k < n; ++k) corners[k] = uint32_t(k);
  }
  return corners;
}

std::vector<uint32_t> triangulate(ImportContext& ctx, std::vector<uint32_t>& corners, int mode,
                                  const std::string& label) {
  if (mode == TINYGLTF_MODE_TRIANGLES) {
    if (corners.size() % 3 != 0)
      fail(label + ": " + std::to_string(corners.size()) + " indices is not a whole number of triangles");
    return std::move(corners);
  }
  std::vector<uint32_t> out;
  if (corners.size() < 3) return out;
  charge(ctx, 3 * (corners.size() - 2) * sizeof(uint32_t), label + " triangulation");
  out.reserve(3 * (corners.size() - 2));
  for (size_t i = 0; i + 2 < corners.size(); ++i) {
    uint32_t a, b, c;
    if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {  // glTF: {v_i, v_i+(1+i%2), v_i+(2-i%2)}
      a = corners[i];
      b = corners[i + 1 + i % 2];
      c = corners[i + 2 - i % 2];
    } else {
      a = corners[i + 1];
      b = corners[i + 2];
      c = corners[0];
    }
    // Repeated indices in strips and fans are restarts, not geometry.
    if (a == b || b == c || a == c) continue;
    out.insert(out.end(), {a, b, c});
  }
  return out;
}

void import_primitive(ImportContext& ctx, Scene& scene, int mesh, int index, int node, int skin) {
  const tinygltf::Model& m = ctx.model;
  const tinygltf::Primitive& src = m.meshes[size_t(mesh)].primitives[size_t(index)];
  const std::string label = "mesh " + std::to_string(mesh) + " primitive " + std::to_string(index);
  const int mode = src.mode < 0 ? TINYGLTF_MODE_TRIANGLES : src.mode;
  if (mode >= TINYGLTF_MODE_POINTS && mode <= TINYGLTF_MODE_LINE_STRIP) {
    scene.warnings.push_back(label + ": " + (mode == TINYGLTF_MODE_POINTS ? "points" : "lines") + " skipped");
    return;
  }
  if (mode > TINYGLTF_MODE_TRIANGLE_FAN) fail(label + ": unknown mode " + std::to_string(mode));
  if (attribute_accessor(src, "POSITION") < 0) {
    scene.warnings.push_back(label + ": no POSITION, skipped");
    return;
  }
  if (src.material < -1 || src.material >= int(m.materials.size()))
    fail(label + ": material " + std::to_string(src.material) + " does not exist");

  Primitive prim;
  prim.mesh = mesh;
  prim.index = index;
  prim.material = src.material;
  prim.skin = skin;
  prim.node = node;
  if (ctx.metadata_only && ctx.metadata_only->count({mesh, index})) {
    // load_scene_head: its vertices and faces come later (the stream); nothing of it is read.
    scene.primitives.push_back(std::move(prim));
    return;
  }
  read_base_vertices(ctx, src, label, prim);
  std::set<std::string> carried = {"POSITION", "NORMAL", "TEXCOORD_0"};
  if (skin >= 0) {
    std::string note = import_influences(ctx, scene, src, node, skin, label, prim, carried);
    if (!note.empty()) scene.warnings.push_back(std::move(note));
  }
  import_attributes(ctx, prim, src, label, carried);
  for (const auto& [name, accessor] : src.attributes)
    if (!carried.count(name)) prim.dropped.push_back(name);
  std::vector<uint32_t> corners = read_corners(ctx, src, prim.positions.size(), label);
  prim.indices = triangulate(ctx, corners, mode, label);
  scene.primitives.push_back(std::move(prim));
}

}  // namespace

void import_primitives(ImportContext& ctx, Scene& scene) {
  const std::vector<MeshInstances> instances = mesh_instances(scene, ctx.model.meshes.size());
  for (size_t mesh = 0; mesh < instances.size(); ++mesh) {
    const MeshInstances& in = instances[mesh];
    if (in.first_node < 0) continue;  // not instanced: not part of what is drawn
    const int node = in.first_skinned >= 0 ? in.first_skinned : in.first_node;
    const int skin = in.first_skinned >= 0 ? scene.nodes[size_t(in.first_skinned)].skin : -1;
    for (int i : in.moved_skinned)
      scene.warnings.push_back("node " + std::to_string(i) + " skins mesh " + std::to_string(mesh) +
                               " and has a transform of its own, which glTF ignores (its joints place it)");
    if (in.skins.size() > 1)
      scene.warnings.push_back("mesh " + std::to_string(mesh) + " is instanced with " + std::to_string(in.skins.size()) +
                               " skins; using skin " + std::to_string(skin) + " of node " + std::to_string(node));
    const size_t first = scene.primitives.size();
    for (size_t p = 0; p < ctx.model.meshes[mesh].primitives.size(); ++p)
      import_primitive(ctx, scene, int(mesh), int(p), node, skin);
    if (skin >= 0) fill_zero_weights(scene, first, int(mesh));
  }
}

}  // namespace pm::importer
