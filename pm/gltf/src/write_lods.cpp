// MSFT_lod: a copy of every rewritten mesh per LOD fraction (its primitives written by
// write_primitives.cpp), and for every original node that instances a rewritten mesh one orphan
// node per level, with the same transform and skin. Coverage halves the fraction: an engine's
// default guess.
#include "write_internal.h"

namespace pm::writer {

LodMeshes add_lod_meshes(tinygltf::Model& m, const WritePlan& plan) {
  LodMeshes lod_mesh;
  for (std::size_t k = 0; k < plan.fractions.size(); ++k)
    for (int mi : plan.touched_meshes) {
      tinygltf::Mesh mesh = m.meshes[mi];
      mesh.name = (mesh.name.empty() ? "mesh" + std::to_string(mi) : mesh.name) + "_LOD" + std::to_string(k + 1);
      lod_mesh[{int(k), mi}] = int(m.meshes.size());
      m.meshes.push_back(std::move(mesh));
    }
  return lod_mesh;
}

namespace {

// Node n's copy for level k (0: the first LOD).
tinygltf::Node lod_node(const tinygltf::Model& m, std::size_t n, std::size_t k, const LodMeshes& lod_mesh) {
  tinygltf::Node lod;
  const tinygltf::Node& base = m.nodes[n];
  lod.name = (base.name.empty() ? "node" + std::to_string(n) : base.name) + "_LOD" + std::to_string(k + 1);
  lod.mesh = lod_mesh.at({int(k), base.mesh});
  lod.skin = base.skin;
  lod.matrix = base.matrix;
  lod.translation = base.translation;
  lod.rotation = base.rotation;
  lod.scale = base.scale;
  return lod;
}

}  // namespace

void add_lod_nodes(tinygltf::Model& m, const WritePlan& plan, const LodMeshes& lod_mesh) {
  if (plan.fractions.empty()) return;
  const std::size_t original_nodes = m.nodes.size();
  for (std::size_t n = 0; n < original_nodes; ++n) {
    if (!plan.touched_meshes.count(m.nodes[n].mesh)) continue;
    Value::Array ids;
    for (std::size_t k = 0; k < plan.fractions.size(); ++k) {
      tinygltf::Node lod = lod_node(m, n, k, lod_mesh);
      ids.push_back(Value(int(m.nodes.size())));
      m.nodes.push_back(std::move(lod));
    }
    tinygltf::Node& node = m.nodes[n];
    Value::Object lod_ext;
    lod_ext["ids"] = Value(std::move(ids));
    node.extensions["MSFT_lod"] = Value(std::move(lod_ext));
    Value::Array coverage;
    for (std::size_t k = 0; k < plan.fractions.size(); ++k) coverage.push_back(Value(0.5 * plan.fractions[k]));
    coverage.push_back(Value(0.0));
    Value::Object extras = node.extras.IsObject() ? node.extras.Get<Value::Object>() : Value::Object{};
    extras["MSFT_screencoverage"] = Value(std::move(coverage));
    node.extras = Value(std::move(extras));
  }
  use_extension(m, "MSFT_lod");
}

}  // namespace pm::writer
