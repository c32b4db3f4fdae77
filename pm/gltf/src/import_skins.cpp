// Skins and what binds vertices to them: each skin's joints and inverse bind matrices; each
// skinned primitive's JOINTS_n/WEIGHTS_n sets; and the vertices whose weights sum to 0 (the spec
// forbids it, exporters write it), which take the weights of the nearest weighted vertex of their
// mesh, found in a uniform grid over the weighted vertices so the search stays near-linear.
#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/gtc/type_ptr.hpp>

#include "import_internal.h"

namespace pm::importer {
namespace {

// Vertex `vertex` of scene primitive `prim`.
struct VertexRef {
  size_t prim;
  size_t vertex;
};

// The vertices of primitives first.. whose weights sum to more than 0, and those whose sum is 0.
struct WeightSums {
  std::vector<VertexRef> weighted, zero;
};

WeightSums sort_by_weight_sum(const Scene& scene, size_t first) {
  WeightSums out;
  for (size_t p = first; p < scene.primitives.size(); ++p) {
    const Primitive& prim = scene.primitives[p];
    for (size_t v = 0; v < prim.weights.size(); ++v) {
      float sum = 0.0f;
      for (float w : prim.weights[v]) sum += w;
      (sum > 0.0f ? out.weighted : out.zero).push_back({p, v});
    }
  }
  return out;
}

// A uniform grid of cells^3 cubes of side `size` from `lo`, each listing the points in it.
struct PointGrid {
  glm::dvec3 lo;
  int cells = 1;
  double size = 0.0;
  std::vector<std::vector<size_t>> points;
};

glm::ivec3 cell_of(const PointGrid& g, const glm::dvec3& p) {
  glm::ivec3 c;
  for (int k = 0; k < 3; ++k) {
    // Clamped in double: a far or non-finite position must not overflow the int conversion.
    const double f = (p[k] - g.lo[k]) / g.size;
    c[k] = f >= double(g.cells - 1) ? g.cells - 1 : f > 0.0 ? int(f) : 0;
  }
  return c;
}

size_t cell_key(const PointGrid& g, const glm::ivec3& c) {
  return (size_t(c.x) * size_t(g.cells) + size_t(c.y)) * size_t(g.cells) + size_t(c.z);
}

PointGrid make_grid(const std::vector<glm::dvec3>& points) {
  PointGrid g;
  glm::dvec3 lo(std::numeric_limits<double>::max()), hi(std::numeric_limits<double>::lowest());
  for (const glm::dvec3& p : points) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  const double extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z, 1e-30});
  g.lo = lo;
  g.cells = std::max(1, std::min(256, int(std::cbrt(double(points.size())))));
  g.size = extent / g.cells;
  g.points.resize(size_t(g.cells) * size_t(g.cells) * size_t(g.cells));
  for (size_t i = 0; i < points.size(); ++i) g.points[cell_key(g, cell_of(g, points[i]))].push_back(i);
  return g;
}

// The point of `points` (listed in `g`) nearest to p, the lowest index among equals: rings of
// cells around p's cell until the ring's nearest possible point is farther than the best.
size_t nearest(const PointGrid& g, const std::vector<glm::dvec3>& points, const glm::dvec3& p) {
  const glm::ivec3 c = cell_of(g, p);
  double best = std::numeric_limits<double>::max();
  size_t best_i = 0;
  for (int ring = 0; ring < g.cells; ++ring) {
    if (best < std::numeric_limits<double>::max() && (ring - 1) * g.size > std::sqrt(best)) break;
    for (int x = c.x - ring; x <= c.x + ring; ++x)
      for (int y = c.y - ring; y <= c.y + ring; ++y)
        for (int z = c.z - ring; z <= c.z + ring; ++z) {
          if (std::max({std::abs(x - c.x), std::abs(y - c.y), std::abs(z - c.z)}) != ring) continue;
          if (x < 0 || y < 0 || z < 0 || x >= g.cells || y >= g.cells || z >= g.cells) continue;
          for (size_t i : g.points[cell_key(g, {x, y, z})]) {
            const glm::dvec3 d = points[i] - p;
            const double d2 = glm::dot(d, d);
            if (d2 < best || (d2 == best && i < best_i)) {
              best = d2;
              best_i = i;
            }
          }
        }
  }
  return best_i;
}

// How many JOINTS_n/WEIGHTS_n sets `src` has in a row from set 0 (which it must have); one past
// kMaxInfluenceSets is left out (listed as dropped).
int influence_sets(const tinygltf::Primitive& src, int node, const std::string& label) {
  if (attribute_accessor(src, "JOINTS_0") < 0 || attribute_accessor(src, "WEIGHTS_0") < 0)
    fail(label + " is skinned by node " + std::to_string(node) + " but has no JOINTS_0/WEIGHTS_0");
  int sets = 1;
  for (int set = 1; set < kMaxInfluenceSets; ++set) {
    const std::string jname = "JOINTS_" + std::to_string(set), wname = "WEIGHTS_" + std::to_string(set);
    const bool j = attribute_accessor(src, jname) >= 0, w = attribute_accessor(src, wname) >= 0;
    if (!j && !w) break;
    if (!j || !w) fail(label + ": " + jname + " and " + wname + " must come together");
    sets = set + 1;
  }
  return sets;
}

}  // namespace

void import_skins(ImportContext& ctx, Scene& scene) {
  const tinygltf::Model& m = ctx.model;
  for (size_t s = 0; s < m.skins.size(); ++s) {
    const tinygltf::Skin& src = m.skins[s];
    const std::string label = "skin " + std::to_string(s);
    Skin skin;
    skin.name = src.name;
    if (src.joints.empty()) fail(label + " has no joints");
    if (src.joints.size() > 65536) fail(label + " has more joints than JOINTS_n can address");
    for (int j : src.joints) {
      if (j < 0 || size_t(j) >= scene.nodes.size()) fail(label + ": joint node " + std::to_string(j) + " does not exist");
      skin.joints.push_back(j);
    }
    if (src.inverseBindMatrices >= 0) {
      std::vector<float> mats =
          read<float>(ctx, src.inverseBindMatrices, TINYGLTF_TYPE_MAT4, {kFloat}, label + " inverseBindMatrices");
      if (mats.size() != 16 * skin.joints.size())
        fail(label + ": inverseBindMatrices has " + std::to_string(mats.size() / 16) + " matrices for " +
             std::to_string(skin.joints.size()) + " joints");
      for (size_t j = 0; j < skin.joints.size(); ++j) skin.inverse_bind.push_back(glm::make_mat4(&mats[16 * j]));
    } else {
      skin.inverse_bind.assign(skin.joints.size(), glm::mat4(1.0f));
    }
    scene.skins.push_back(std::move(skin));
  }
}

void import_influences(ImportContext& ctx, const Scene& scene, const tinygltf::Primitive& src, int node, int skin,
                       const std::string& label, Primitive& prim, std::set<std::string>& carried) {
  const size_t n = prim.positions.size();
  const size_t joint_count = scene.skins[size_t(skin)].joints.size();
  prim.influence_sets = influence_sets(src, node, label);
  charge(ctx, n * (sizeof(JointSet) + sizeof(WeightSet)), label + " skin data");
  prim.joints.assign(n, JointSet{});
  prim.weights.assign(n, WeightSet{});
  for (int set = 0; set < prim.influence_sets; ++set) {
    const std::string jname = "JOINTS_" + std::to_string(set), wname = "WEIGHTS_" + std::to_string(set);
    carried.insert(jname);
    carried.insert(wname);
    const std::vector<float> j = read_vertex(ctx, src, jname, TINYGLTF_TYPE_VEC4, {kUByte, kUShort}, label, n);
    const std::vector<float> w = read_vertex(ctx, src, wname, TINYGLTF_TYPE_VEC4, {kFloat, kUByteN, kUShortN}, label, n);
    for (size_t v = 0; v < n; ++v)
      for (int k = 0; k < 4; ++k) {
        if (j[4 * v + k] >= float(joint_count))
          fail(label + " " + jname + " vertex " + std::to_string(v) + ": joint " + std::to_string(int(j[4 * v + k])) +
               " is past skin " + std::to_string(skin) + "'s " + std::to_string(joint_count) + " joints");
        prim.joints[v][size_t(4 * set + k)] = uint16_t(j[4 * v + k]);
        prim.weights[v][size_t(4 * set + k)] = w[4 * v + k];
      }
  }
  // (A zero sum is filled in by fill_zero_weights once the whole mesh is read.)
  for (size_t v = 0; v < n; ++v)
    for (float w : prim.weights[v])
      if (w < 0.0f) fail(label + " vertex " + std::to_string(v) + ": negative weight " + std::to_string(w));
}

void fill_zero_weights(Scene& scene, size_t first, int mesh) {
  const WeightSums sums = sort_by_weight_sum(scene, first);
  if (sums.zero.empty()) return;
  if (sums.weighted.empty())
    fail("mesh " + std::to_string(mesh) + ": the weights of every vertex sum to 0 (no vertex is bound to a joint)");
  auto pos = [&](const VertexRef& r) { return glm::dvec3(scene.primitives[r.prim].positions[r.vertex]); };
  std::vector<glm::dvec3> points;
  points.reserve(sums.weighted.size());
  for (const VertexRef& r : sums.weighted) points.push_back(pos(r));
  const PointGrid grid = make_grid(points);
  for (const VertexRef& z : sums.zero) {
    const VertexRef& from = sums.weighted[nearest(grid, points, pos(z))];
    scene.primitives[z.prim].joints[z.vertex] = scene.primitives[from.prim].joints[from.vertex];
    scene.primitives[z.prim].weights[z.vertex] = scene.primitives[from.prim].weights[from.vertex];
  }
  scene.warnings.push_back("mesh " + std::to_string(mesh) + ": " + std::to_string(sums.zero.size()) +
                           " vertices with weights summing to 0 took the weights of their nearest weighted vertex");
}

}  // namespace pm::importer
