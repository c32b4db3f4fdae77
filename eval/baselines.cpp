#include "eval/baselines.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <tuple>

#include <meshoptimizer.h>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Core/System/omstream.hh>
#include <OpenMesh/Tools/Decimater/DecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>

namespace pm::eval {
namespace {

// Triangles whose three indices are in range and corners finite; the simplifiers assume that.
std::vector<uint32_t> valid_indices(const SkinnedMesh& mesh) {
  std::vector<uint32_t> out;
  out.reserve(mesh.indices.size());
  const std::size_t n = mesh.positions.size();
  for (std::size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const uint32_t a = mesh.indices[t], b = mesh.indices[t + 1], c = mesh.indices[t + 2];
    if (a >= n || b >= n || c >= n) continue;
    const auto ok = [&](uint32_t v) {
      const glm::vec3& p = mesh.positions[v];
      return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
    };
    if (ok(a) && ok(b) && ok(c)) out.insert(out.end(), {a, b, c});
  }
  return out;
}

// The vertices `indices` use, renumbered in first-use order, each with its own skin data.
SkinnedMesh compact(const SkinnedMesh& mesh, const std::vector<uint32_t>& indices) {
  SkinnedMesh out;
  out.influences = mesh.influences;
  constexpr uint32_t kUnused = std::numeric_limits<uint32_t>::max();
  std::vector<uint32_t> remap(mesh.positions.size(), kUnused);
  out.indices.reserve(indices.size());
  for (uint32_t v : indices) {
    if (remap[v] == kUnused) {
      remap[v] = uint32_t(out.positions.size());
      out.positions.push_back(mesh.positions[v]);
      out.joints.push_back(v < mesh.joints.size() ? mesh.joints[v] : JointSet{});
      out.weights.push_back(v < mesh.weights.size() ? mesh.weights[v] : WeightSet{});
    }
    out.indices.push_back(remap[v]);
  }
  return out;
}

}  // namespace

SkinnedMesh simplify_meshopt(const SkinnedMesh& mesh, std::size_t target_triangles) {
  std::vector<uint32_t> indices = valid_indices(mesh);
  if (indices.empty() || mesh.positions.empty()) return compact(mesh, indices);
  std::vector<uint32_t> out(indices.size());
  // target_error 1.0 is the whole mesh's extent (errors are relative), i.e. no error limit: stop at
  // the target count or when no collapse is left.
  const std::size_t count =
      meshopt_simplify(out.data(), indices.data(), indices.size(), &mesh.positions[0].x, mesh.positions.size(),
                       sizeof(glm::vec3), 3 * target_triangles, 1.0f, 0, nullptr);
  out.resize(count);
  return compact(mesh, out);
}

SkinnedMesh simplify_openmesh(const SkinnedMesh& mesh, std::size_t target_triangles) {
  using Mesh = OpenMesh::TriMesh_ArrayKernelT<>;
  using Decimater = OpenMesh::Decimater::DecimaterT<Mesh>;
  using ModQuadric = OpenMesh::Decimater::ModQuadricT<Mesh>::Handle;

  const std::vector<uint32_t> indices = valid_indices(mesh);
  Mesh om;
  // Skin data of the source vertex each OpenMesh vertex came from (the first wedge at its position).
  OpenMesh::VPropHandleT<uint32_t> source;
  om.add_property(source);

  // Weld wedges by exact position: a halfedge mesh cannot split at UV/normal seams.
  std::map<std::tuple<float, float, float>, Mesh::VertexHandle> welded;
  std::vector<Mesh::VertexHandle> handle(mesh.positions.size());
  std::vector<bool> made(mesh.positions.size(), false);
  auto vertex_of = [&](uint32_t v) {
    if (made[v]) return handle[v];
    const glm::vec3& p = mesh.positions[v];
    auto [it, inserted] = welded.try_emplace(std::make_tuple(p.x, p.y, p.z));
    if (inserted) {
      it->second = om.add_vertex(Mesh::Point(p.x, p.y, p.z));
      om.property(source, it->second) = v;
    }
    made[v] = true;
    return handle[v] = it->second;
  };

  // Non-manifold faces are rejected by add_face (it reports on omerr); skip them quietly.
  const bool was_enabled = omerr().is_enabled();
  omerr().disable();
  for (std::size_t t = 0; t < indices.size(); t += 3) {
    const Mesh::VertexHandle a = vertex_of(indices[t]), b = vertex_of(indices[t + 1]), c = vertex_of(indices[t + 2]);
    if (a == b || b == c || a == c) continue;  // degenerate after welding
    om.add_face(a, b, c);
  }

  if (om.n_faces() > target_triangles) {
    Decimater decimater(om);
    ModQuadric quadric;
    decimater.add(quadric);
    decimater.module(quadric).unset_max_err();  // also makes it non-binary: priority only
    if (decimater.initialize()) decimater.decimate_to_faces(0, target_triangles);
    om.garbage_collection();
  }
  if (was_enabled) omerr().enable();

  SkinnedMesh out;
  out.influences = mesh.influences;
  out.positions.reserve(om.n_vertices());
  for (const Mesh::VertexHandle v : om.vertices()) {
    const Mesh::Point& p = om.point(v);
    const uint32_t s = om.property(source, v);
    out.positions.emplace_back(p[0], p[1], p[2]);
    out.joints.push_back(s < mesh.joints.size() ? mesh.joints[s] : JointSet{});
    out.weights.push_back(s < mesh.weights.size() ? mesh.weights[s] : WeightSet{});
  }
  out.indices.reserve(3 * om.n_faces());
  for (const Mesh::FaceHandle f : om.faces()) {
    for (const Mesh::VertexHandle v : om.fv_range(f)) out.indices.push_back(uint32_t(v.idx()));
  }
  // Vertices left without faces (isolated after welding or skipped faces) are harmless but unused.
  return compact(out, out.indices);
}

}  // namespace pm::eval
