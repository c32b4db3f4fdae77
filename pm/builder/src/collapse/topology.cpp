// Connectivity and vertex kinds: which vertices may move, and how (see simplifier.h).
#include <algorithm>
#include <tuple>
#include <unordered_map>

#include "simplifier.h"

namespace pm::detail {

CollapseMesh make_mesh(Domain& d, const PoseJoints& poses) {
  CollapseMesh m;
  const std::size_t V = d.positions.size(), F = d.face_wedges.size();
  m.domain = &d;
  for (std::size_t v = 0; v < V; ++v)
    for (int k = 0; k < kMaxInfluences; ++k)
      if (d.weights[v][k] > 0.0f && d.joints[v][k] >= poses[0].size())
        throw Failure("vertex " + std::to_string(v) + " uses joint " + std::to_string(d.joints[v][k]) +
                      " but the skin has " + std::to_string(poses[0].size()) + " joints");
  // About one new wedge per wedge collapsed away: room for that up front, so the array does not
  // double (old and new copies at once) early in the build, while every per-pose array is live.
  m.wedges.reserve(2 * d.wedges.size() + 64);
  m.wedges.resize(d.wedges.size());
  for (std::size_t i = 0; i < d.wedges.size(); ++i) {
    DomainWedge& w = d.wedges[i];
    FullWedge& o = m.wedges[i];
    o.position = glm::vec3(d.positions[w.vertex]);
    o.normal = w.normal;
    o.uv = w.uv;
    o.attrs = std::move(w.attrs);
    o.joints = d.joints[w.vertex];
    o.weights = d.weights[w.vertex];
    o.primitive = w.primitive;
  }
  m.fw.swap(d.face_wedges);
  m.fv.resize(F);
  m.face_alive.assign(F, 1);
  m.primitive_faces.assign(d.primitives.size(), 0);
  for (const auto& fw : m.fw) ++m.primitive_faces[m.wedges[fw[0]].primitive];
  m.vf.assign(V, {});
  for (std::size_t f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) {
      m.fv[f][k] = d.wedges[m.fw[f][k]].vertex;
      m.vf[m.fv[f][k]].push_back(uint32_t(f));
    }
  std::vector<DomainWedge>().swap(d.wedges);  // its attributes are the mesh's now
  m.x.swap(d.positions);
  m.joints.swap(d.joints);
  m.weights.swap(d.weights);
  m.alive.assign(V, 1);
  m.version.assign(V, 0);
  return m;
}

namespace {

// Manifold: interior, no seam; Border: on one border chain; Seam: on one seam chain; else Locked.
// Both kinds at once: with uv seams (strict) and without (geometric).
std::pair<Kind, Kind> classify_vertex(const CollapseMesh& m, uint32_t v) {
  if (m.topo_locked[v] || m.vf[v].empty()) return {Kind::kLocked, Kind::kLocked};
  // (neighbour, face, wedge at v, wedge at the neighbour) for both edges of each face at v
  std::array<std::array<uint32_t, 4>, 64> edges;
  std::size_t n = 0;
  for (uint32_t f : m.vf[v]) {
    int k = m.fv[f][0] == v ? 0 : m.fv[f][1] == v ? 1 : 2;
    for (int d : {1, 2}) {
      if (n == edges.size()) return {Kind::kLocked, Kind::kLocked};  // a vertex of degree > 32 stays as it is
      int o = (k + d) % 3;
      edges[n++] = {m.fv[f][o], f, m.fw[f][k], m.fw[f][o]};
    }
  }
  for (std::size_t i = 1; i < n; ++i)  // insertion sort: a dozen entries, mostly in order
    for (std::size_t k = i; k > 0 && edges[k] < edges[k - 1]; --k) std::swap(edges[k], edges[k - 1]);
  int border = 0, seam_uv = 0, seam_geom = 0;
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j < n && edges[j][0] == edges[i][0]) ++j;
    if (j - i == 1) {
      ++border;
    } else if (j - i == 2) {
      for (bool uv : {true, false})
        (uv ? seam_uv : seam_geom) += seam_between(m, edges[i][2], edges[i + 1][2], uv) ||
                                      seam_between(m, edges[i][3], edges[i + 1][3], uv);
    } else {
      return {Kind::kLocked, Kind::kLocked};
    }
    i = j;
  }
  auto kind = [&](int seam) {
    if (border == 0 && seam == 0) return Kind::kManifold;
    if (border == 2 && seam == 0) return Kind::kBorder;
    if (border == 0 && seam == 2) return Kind::kSeam;
    return Kind::kLocked;
  };
  return {kind(seam_uv), kind(seam_geom)};
}

// Non-manifold or inconsistently oriented edges lock their vertices for good.
void lock_bad_edges(CollapseMesh& m) {
  std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>> edges;  // faces, face of the first
  edges.reserve(m.fv.size() * 2);
  for (uint32_t f = 0; f < m.fv.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      uint32_t u = m.fv[f][k], v = m.fv[f][(k + 1) % 3];
      auto& e = edges[edge_key(u, v)];
      if (e.first == 1) {
        const auto& g = m.fv[e.second];
        for (int c = 0; c < 3; ++c)
          if (g[c] == u && g[(c + 1) % 3] == v) m.topo_locked[u] = m.topo_locked[v] = 1;  // same direction
      }
      if (e.first == 0) e.second = f;
      ++e.first;
    }
  for (auto& [key, e] : edges)
    if (e.first > 2) m.topo_locked[key >> 32] = m.topo_locked[key & 0xffffffffu] = 1;
}

// One fan only: faces around v connected through edges at v (a bow-tie vertex is locked).
void lock_bow_ties(CollapseMesh& m) {
  std::vector<uint32_t> stack;
  std::vector<uint8_t> seen;
  for (uint32_t v = 0; v < m.vf.size(); ++v) {
    const std::vector<uint32_t>& faces = m.vf[v];
    if (faces.empty() || m.topo_locked[v]) continue;
    seen.assign(faces.size(), 0);
    stack.assign(1, 0);
    seen[0] = 1;
    std::size_t reached = 1;
    while (!stack.empty()) {
      uint32_t i = stack.back();
      stack.pop_back();
      for (uint32_t j = 0; j < faces.size(); ++j) {
        if (seen[j]) continue;
        bool shared = false;
        for (int c = 0; c < 3; ++c)
          for (int n = 0; n < 3; ++n)
            shared = shared || (m.fv[faces[i]][c] == m.fv[faces[j]][n] && m.fv[faces[i]][c] != v);
        if (shared) {
          seen[j] = 1;
          ++reached;
          stack.push_back(j);
        }
      }
    }
    if (reached != faces.size()) m.topo_locked[v] = 1;
  }
}

}  // namespace

void classify(CollapseMesh& m) {
  const std::size_t V = m.x.size();
  m.topo_locked.assign(V, 0);
  lock_bad_edges(m);
  lock_bow_ties(m);
  m.kind.resize(V);
  m.gkind.resize(V);
  for (uint32_t v = 0; v < V; ++v) {
    std::tie(m.kind[v], m.gkind[v]) = classify_vertex(m, v);
  }
  for (uint32_t f = 0; f < m.fv.size(); ++f)
    m.non_manifold_faces += m.topo_locked[m.fv[f][0]] || m.topo_locked[m.fv[f][1]] || m.topo_locked[m.fv[f][2]];
}

Mode mode(const CollapseMesh& m, uint32_t a, uint32_t b, uint32_t* fixed, bool uv) {
  Kind ka = uv ? m.kind[a] : m.gkind[a], kb = uv ? m.kind[b] : m.gkind[b];
  if (ka == Kind::kLocked && kb == Kind::kLocked) return Mode::kIllegal;
  if (ka == Kind::kManifold && kb == Kind::kManifold) return Mode::kFree;
  if (ka == Kind::kManifold) { *fixed = b; return Mode::kFixed; }
  if (kb == Kind::kManifold) { *fixed = a; return Mode::kFixed; }
  // Both constrained: only along a border or seam edge of the matching kind.
  uint32_t faces[2];
  std::size_t count = 0;
  for (uint32_t f : m.vf[a])
    if (m.fv[f][0] == b || m.fv[f][1] == b || m.fv[f][2] == b) {
      if (count < 2) faces[count] = f;
      ++count;
    }
  bool border_edge = count == 1;
  bool seam_edge = false;
  if (count == 2) {
    for (int k = 0; k < 3; ++k)
      for (int c = 0; c < 3; ++c)
        if (m.fv[faces[0]][k] == m.fv[faces[1]][c] && (m.fv[faces[0]][k] == a || m.fv[faces[0]][k] == b) &&
            seam_between(m, m.fw[faces[0]][k], m.fw[faces[1]][c], uv))
          seam_edge = true;
  }
  auto along = [&](Kind k) { return (k == Kind::kBorder && border_edge) || (k == Kind::kSeam && seam_edge); };
  if (ka == Kind::kLocked) { *fixed = a; return along(kb) ? Mode::kFixed : Mode::kIllegal; }
  if (kb == Kind::kLocked) { *fixed = b; return along(ka) ? Mode::kFixed : Mode::kIllegal; }
  if (ka != kb) return Mode::kIllegal;
  return along(ka) ? Mode::kSegment : Mode::kIllegal;
}

// Kinds around the new vertex can change (a seam broken, a border shortened): classify again.
bool reclassify_around(CollapseMesh& m, uint32_t b, const std::vector<uint32_t>& ring, std::vector<uint32_t>* rekinded) {
  rekinded->clear();
  for (uint32_t v : ring) {
    const auto [k, g] = classify_vertex(m, v);
    if (k != m.kind[v] || g != m.gkind[v]) {
      ++m.version[v];  // its queued edges were costed under the old kind
      rekinded->push_back(v);
    }
    m.kind[v] = k;
    m.gkind[v] = g;
  }
  const auto [k, g] = classify_vertex(m, b);
  const bool b_rekinded = k != m.kind[b] || g != m.gkind[b];
  m.kind[b] = k;
  m.gkind[b] = g;
  return b_rekinded;
}

void edge_faces(const CollapseMesh& m, uint32_t a, uint32_t b, std::vector<uint32_t>* out) {
  out->clear();
  for (uint32_t f : m.vf[a])
    if (m.fv[f][0] == b || m.fv[f][1] == b || m.fv[f][2] == b) out->push_back(f);
}

void neighbours(const CollapseMesh& m, uint32_t v, std::vector<uint32_t>* out) {
  out->clear();
  for (uint32_t f : m.vf[v])
    for (int k = 0; k < 3; ++k)
      if (m.fv[f][k] != v) out->push_back(m.fv[f][k]);
  std::sort(out->begin(), out->end());
  out->erase(std::unique(out->begin(), out->end()), out->end());
}

}  // namespace pm::detail
