// Greedy edge collapses ordered by quadric error summed (or maxed) over several poses.
//
// Each vertex keeps one quadric per training pose, built from its faces in that pose. Collapsing
// (a, b) into c with bind position x and weights w(t) = (1-t) w_a + t w_b puts c at
// y_p = S_p(w) x in pose p, where S_p(w) = sum_j w_j J_pj is affine in x, so the error over all
// poses is quadratic in x for a fixed t (DESIGN.md, Math).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <queue>
#include <unordered_map>
#include <cstdio>
#include <cstdlib>

#include "build_internal.h"

namespace pm::detail {
namespace {

enum class Kind : uint8_t { kManifold, kBorder, kSeam, kLocked };
enum class Mode : uint8_t { kIllegal, kFree, kFixed, kSegment };

constexpr double kBoundaryWeight = 2.0;   // weight of the planes that hold borders and seams
constexpr double kMinNormalCos = 0.05;    // a face may turn by up to ~87 degrees in one collapse
constexpr double kMinQuality = 0.02;      // 4 sqrt(3) area / sum of squared edges (1 = equilateral)

// y = S [x; 1]
glm::dvec3 apply(const Affine& s, const glm::dvec3& x) {
  const double* m = s.m;
  return {m[0] * x.x + m[1] * x.y + m[2] * x.z + m[3], m[4] * x.x + m[5] * x.y + m[6] * x.z + m[7],
          m[8] * x.x + m[9] * x.y + m[10] * x.z + m[11]};
}

Affine blend(const Affine& a, const Affine& b, double t) {
  Affine r;
  for (int i = 0; i < 12; ++i) r.m[i] = (1.0 - t) * a.m[i] + t * b.m[i];
  return r;
}

double quality(const glm::dvec3& p0, const glm::dvec3& p1, const glm::dvec3& p2, glm::dvec3* normal) {
  glm::dvec3 n = glm::cross(p1 - p0, p2 - p0);
  if (normal) *normal = n;
  double edges = glm::dot(p1 - p0, p1 - p0) + glm::dot(p2 - p1, p2 - p1) + glm::dot(p0 - p2, p0 - p2);
  if (!(edges > 0.0)) return 0.0;
  return 2.0 * std::sqrt(3.0) * glm::length(n) / edges;  // 4 sqrt(3) * (|n| / 2) / edges
}

// Solves H x = -g; false when H is too ill-conditioned for the answer to mean anything.
bool solve3(const double h[6], const glm::dvec3& g, glm::dvec3* x) {
  // h: 00 01 02 11 12 22
  double a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5];
  double c00 = d * f - e * e, c01 = c * e - b * f, c02 = b * e - c * d;
  double det = a * c00 + b * c01 + c * c02;
  double trace = a + d + f;
  if (!(trace > 0.0) || !(std::abs(det) > 1e-9 * trace * trace * trace)) return false;
  double c11 = a * f - c * c, c12 = b * c - a * e, c22 = a * d - b * b;
  glm::dvec3 r = -g;
  *x = glm::dvec3(c00 * r.x + c01 * r.y + c02 * r.z, c01 * r.x + c11 * r.y + c12 * r.z,
                  c02 * r.x + c12 * r.y + c22 * r.z) / det;
  return std::isfinite(x->x) && std::isfinite(x->y) && std::isfinite(x->z);
}

struct Place {
  double cost = std::numeric_limits<double>::infinity();
  glm::dvec3 x{0.0};
  double t_attr = 0.0;  // interpolation of uv/normal: where x lies between a and b
  double t_weight = 0.0;
  float error = 0.0f;
};

struct HeapEntry {
  double cost;
  uint32_t a, b, va, vb;
  bool operator<(const HeapEntry& o) const { return cost > o.cost; }  // min-heap
};

class Simplifier {
 public:
  Simplifier(const Domain& d, const PoseJoints& poses, const BuildOptions& options)
      : d_(d), poses_(poses), opt_(options), P_(int(poses.size())) {}

  Simplified run();

 private:
  void init_mesh();
  void classify();
  void init_quadrics();
  Affine skin_matrix(int p, const JointSet& j, const WeightSet& w) const;
  void blend_weights(uint32_t a, uint32_t b, double t, JointSet* j, WeightSet* w, bool* exact) const;
  double weight_t(uint32_t a, uint32_t b, const glm::dvec3& x) const;
  double attr_t(uint32_t a, uint32_t b, const glm::dvec3& x) const;
  Mode mode(uint32_t a, uint32_t b, uint32_t* fixed) const;
  void edge_faces(uint32_t a, uint32_t b, std::vector<uint32_t>* out) const;
  bool evaluate(uint32_t a, uint32_t b, Place* best);
  void try_point(uint32_t a, uint32_t b, const glm::dvec3& x, Place* best);
  bool solve_joint(uint32_t a, uint32_t b, double t, glm::dvec3* x) const;
  void solve_per_pose(uint32_t a, uint32_t b, Place* best);
  void search_segment(uint32_t a, uint32_t b, Place* best);
  bool legal(uint32_t a, uint32_t b, const Place& place, const JointSet& j, const WeightSet& w);
  void collapse(uint32_t a, uint32_t b, const Place& place);
  void push_edges(uint32_t v);
  void neighbours(uint32_t v, std::vector<uint32_t>* out) const;

  // A texture or material discontinuity (a seam constrains movement); normals alone may differ
  // across an edge (flat shading, creases) without constraining it.
  bool seam_between(uint32_t w1, uint32_t w2) const {
    return w1 != w2 && (wedges_[w1].primitive != wedges_[w2].primitive || wedges_[w1].uv != wedges_[w2].uv);
  }

  const Domain& d_;
  const PoseJoints& poses_;
  const BuildOptions& opt_;
  int P_;

  std::vector<std::array<uint32_t, 3>> fv_, fw_;
  std::vector<uint8_t> face_alive_;
  std::vector<std::vector<uint32_t>> vf_;
  std::vector<Kind> kind_;
  std::vector<uint32_t> version_;
  std::vector<uint8_t> alive_;
  std::vector<glm::dvec3> x_;
  std::vector<JointSet> joints_;
  std::vector<WeightSet> weights_;
  std::vector<Quadric> q_;       // vertex * P + p
  std::vector<Affine> s_;        // vertex * P + p: skinning matrix of the vertex's weights
  std::vector<glm::dvec3> y_;    // vertex * P + p: posed position
  std::vector<FullWedge> wedges_;
  std::vector<uint32_t> wedge_vertex_;
  std::priority_queue<HeapEntry> heap_;
  std::vector<Ecol> ecols_;
  std::size_t non_manifold_faces_ = 0;
  std::size_t dbg_[8] = {};

  // scratch
  std::vector<Quadric> qsum_;
  std::vector<Affine> sa_;
  std::vector<uint32_t> tmp_faces_, tmp_verts_;
};

Affine Simplifier::skin_matrix(int p, const JointSet& j, const WeightSet& w) const {
  Affine r{};
  const std::vector<Affine>& joints = poses_[p];
  for (int k = 0; k < kMaxInfluences; ++k) {
    if (!(w[k] > 0.0f)) continue;
    const Affine& m = joints[j[k]];
    for (int i = 0; i < 12; ++i) r.m[i] += double(w[k]) * m.m[i];
  }
  return r;
}

void Simplifier::init_mesh() {
  const std::size_t V = d_.positions.size(), F = d_.face_wedges.size();
  x_ = d_.positions;
  joints_ = d_.joints;
  weights_ = d_.weights;
  for (std::size_t v = 0; v < V; ++v)
    for (int k = 0; k < kMaxInfluences; ++k)
      if (weights_[v][k] > 0.0f && joints_[v][k] >= poses_[0].size())
        throw Failure("vertex " + std::to_string(v) + " uses joint " + std::to_string(joints_[v][k]) +
                      " but the skin has " + std::to_string(poses_[0].size()) + " joints");
  wedges_.resize(d_.wedges.size());
  wedge_vertex_.resize(d_.wedges.size());
  for (std::size_t i = 0; i < d_.wedges.size(); ++i) {
    const DomainWedge& w = d_.wedges[i];
    FullWedge& o = wedges_[i];
    o.position = glm::vec3(d_.positions[w.vertex]);
    o.normal = w.normal;
    o.uv = w.uv;
    o.joints = d_.joints[w.vertex];
    o.weights = d_.weights[w.vertex];
    o.primitive = w.primitive;
    wedge_vertex_[i] = w.vertex;
  }
  fw_ = d_.face_wedges;
  fv_.resize(F);
  face_alive_.assign(F, 1);
  vf_.assign(V, {});
  for (std::size_t f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) {
      fv_[f][k] = d_.wedges[fw_[f][k]].vertex;
      vf_[fv_[f][k]].push_back(uint32_t(f));
    }
  alive_.assign(V, 1);
  version_.assign(V, 0);
}

void Simplifier::classify() {
  const std::size_t V = x_.size();
  struct EdgeInfo {
    uint32_t faces = 0;
    uint32_t f0 = 0;
    bool seam = false, bad = false;
  };
  std::unordered_map<uint64_t, EdgeInfo> edges;
  edges.reserve(fv_.size() * 2);
  std::vector<uint32_t> border(V, 0), seam(V, 0);
  std::vector<uint8_t> locked(V, 0);
  auto wedge_at = [&](uint32_t f, uint32_t v) {
    for (int k = 0; k < 3; ++k)
      if (fv_[f][k] == v) return fw_[f][k];
    return ~0u;
  };
  for (uint32_t f = 0; f < fv_.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      uint32_t u = fv_[f][k], v = fv_[f][(k + 1) % 3];
      uint64_t key = (uint64_t(std::min(u, v)) << 32) | std::max(u, v);
      EdgeInfo& e = edges[key];
      if (e.faces == 1) {
        uint32_t g = e.f0;
        // Consistent orientation: the other face runs the edge the other way.
        bool same_direction = false;
        for (int m = 0; m < 3; ++m)
          if (fv_[g][m] == u && fv_[g][(m + 1) % 3] == v) same_direction = true;
        if (same_direction) e.bad = true;
        if (seam_between(wedge_at(f, u), wedge_at(g, u)) || seam_between(wedge_at(f, v), wedge_at(g, v))) e.seam = true;
      }
      if (e.faces == 0) e.f0 = f;
      ++e.faces;
    }
  std::vector<uint8_t> face_bad(fv_.size(), 0);
  for (auto& [key, e] : edges) {
    uint32_t u = uint32_t(key >> 32), v = uint32_t(key & 0xffffffffu);
    if (e.faces == 1) {
      ++border[u];
      ++border[v];
    } else if (e.faces == 2 && !e.bad) {
      if (e.seam) {
        ++seam[u];
        ++seam[v];
      }
    } else {
      locked[u] = locked[v] = 1;  // non-manifold or inconsistently oriented: keep as is
    }
  }
  for (uint32_t f = 0; f < fv_.size(); ++f)
    for (int k = 0; k < 3; ++k)
      if (locked[fv_[f][k]]) face_bad[f] = 1;

  kind_.assign(V, Kind::kLocked);
  std::vector<uint32_t> stack;
  for (uint32_t v = 0; v < V; ++v) {
    const std::vector<uint32_t>& faces = vf_[v];
    if (faces.empty() || locked[v]) continue;
    // One fan only: faces around v connected through edges at v (a bow-tie vertex is locked).
    std::vector<uint8_t> seen(faces.size(), 0);
    stack.assign(1, 0);
    seen[0] = 1;
    std::size_t reached = 1;
    while (!stack.empty()) {
      uint32_t i = stack.back();
      stack.pop_back();
      for (uint32_t j = 0; j < faces.size(); ++j) {
        if (seen[j]) continue;
        int shared = 0;
        for (int m = 0; m < 3; ++m)
          for (int n = 0; n < 3; ++n)
            if (fv_[faces[i]][m] == fv_[faces[j]][n] && fv_[faces[i]][m] != v) ++shared;
        if (shared > 0) {
          seen[j] = 1;
          ++reached;
          stack.push_back(j);
        }
      }
    }
    if (reached != faces.size()) continue;
    if (border[v] == 0 && seam[v] == 0)
      kind_[v] = Kind::kManifold;
    else if (border[v] == 2 && seam[v] == 0)
      kind_[v] = Kind::kBorder;
    else if (border[v] == 0 && seam[v] == 2)
      kind_[v] = Kind::kSeam;
  }
  for (uint8_t b : face_bad) non_manifold_faces_ += b;
}

void Simplifier::init_quadrics() {
  const std::size_t V = x_.size();
  q_.assign(V * P_, Quadric{});
  s_.resize(V * P_);
  y_.resize(V * P_);
  for (std::size_t v = 0; v < V; ++v)
    for (int p = 0; p < P_; ++p) {
      s_[v * P_ + p] = skin_matrix(p, joints_[v], weights_[v]);
      y_[v * P_ + p] = apply(s_[v * P_ + p], x_[v]);
    }
  // Border and seam edges: each face adds a plane through the edge, perpendicular to itself.
  std::unordered_map<uint64_t, uint32_t> edge_count;
  std::unordered_map<uint64_t, uint8_t> edge_seam;
  for (uint32_t f = 0; f < fv_.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      uint32_t u = fv_[f][k], v = fv_[f][(k + 1) % 3];
      ++edge_count[(uint64_t(std::min(u, v)) << 32) | std::max(u, v)];
    }
  auto is_constrained = [&](uint32_t f, int k) {
    uint32_t u = fv_[f][k], v = fv_[f][(k + 1) % 3];
    uint64_t key = (uint64_t(std::min(u, v)) << 32) | std::max(u, v);
    if (edge_count[key] != 2) return true;
    // Seam: the neighbouring face uses other wedges on this edge.
    for (uint32_t g : vf_[u]) {
      if (g == f) continue;
      bool has_v = false;
      for (int m = 0; m < 3; ++m) has_v = has_v || fv_[g][m] == v;
      if (!has_v) continue;
      for (int m = 0; m < 3; ++m) {
        if (fv_[g][m] == u && seam_between(fw_[g][m], fw_[f][k])) return true;
        if (fv_[g][m] == v && seam_between(fw_[g][m], fw_[f][(k + 1) % 3])) return true;
      }
    }
    return false;
  };
  for (uint32_t f = 0; f < fv_.size(); ++f) {
    std::array<bool, 3> constrained{};
    for (int k = 0; k < 3; ++k) constrained[k] = is_constrained(f, k);
    for (int p = 0; p < P_; ++p) {
      glm::dvec3 y0 = y_[fv_[f][0] * P_ + p], y1 = y_[fv_[f][1] * P_ + p], y2 = y_[fv_[f][2] * P_ + p];
      glm::dvec3 n = glm::cross(y1 - y0, y2 - y0);
      double len = glm::length(n);
      if (!(len > 0.0)) continue;
      n /= len;
      Quadric q;
      q.add_plane(n, -glm::dot(n, y0), 0.5 * len);
      q.area = 0.5 * len;
      for (int k = 0; k < 3; ++k) q_[fv_[f][k] * P_ + p].add(q);
      const glm::dvec3 ys[3] = {y0, y1, y2};
      for (int k = 0; k < 3; ++k) {
        if (!constrained[k]) continue;
        glm::dvec3 e = ys[(k + 1) % 3] - ys[k];
        glm::dvec3 m = glm::cross(e, n);
        double ml = glm::length(m);
        if (!(ml > 0.0)) continue;
        m /= ml;
        Quadric c;
        c.add_plane(m, -glm::dot(m, ys[k]), kBoundaryWeight * glm::dot(e, e));
        q_[fv_[f][k] * P_ + p].add(c);
        q_[fv_[f][(k + 1) % 3] * P_ + p].add(c);
      }
    }
  }
}

// Weight of b in the new vertex's skin weights (DESIGN.md: Eq. 2 corrected, or as printed).
double Simplifier::weight_t(uint32_t a, uint32_t b, const glm::dvec3& x) const {
  double d1 = glm::length(x - x_[a]), d2 = glm::length(x - x_[b]);
  if (!(d1 + d2 > 0.0)) return 0.5;
  return opt_.weights == WeightRule::kBarycentric ? d1 / (d1 + d2) : d2 / (d1 + d2);
}

double Simplifier::attr_t(uint32_t a, uint32_t b, const glm::dvec3& x) const {
  double d1 = glm::length(x - x_[a]), d2 = glm::length(x - x_[b]);
  return d1 + d2 > 0.0 ? d1 / (d1 + d2) : 0.5;
}

// w = (1-t) w_a + t w_b pruned to the output's influence limit. `exact` tells whether no
// influence was pruned, so that S(w) is exactly the blend of the endpoints' skinning matrices.
void Simplifier::blend_weights(uint32_t a, uint32_t b, double t, JointSet* j, WeightSet* w, bool* exact) const {
  if (t <= 0.0 || t >= 1.0) {  // an endpoint's weights, bit for bit
    *j = t <= 0.0 ? joints_[a] : joints_[b];
    *w = t <= 0.0 ? weights_[a] : weights_[b];
    *exact = true;
    return;
  }
  JointSet jj{};
  WeightSet ww{};
  std::array<uint16_t, 2 * kMaxInfluences> uj{};
  std::array<double, 2 * kMaxInfluences> uw{};
  int n = 0;
  auto add = [&](const JointSet& js, const WeightSet& ws, double f) {
    for (int k = 0; k < kMaxInfluences; ++k) {
      if (!(ws[k] > 0.0f) || f <= 0.0) continue;
      int m = 0;
      while (m < n && uj[m] != js[k]) ++m;
      if (m == n) {
        uj[n] = js[k];
        uw[n++] = 0.0;
      }
      uw[m] += f * ws[k];
    }
  };
  add(joints_[a], weights_[a], 1.0 - t);
  add(joints_[b], weights_[b], t);
  *exact = n <= d_.influence_limit;
  // Largest first; a stable pick of at most kMaxInfluences before the real pruning.
  std::array<int, 2 * kMaxInfluences> order{};
  for (int m = 0; m < n; ++m) order[m] = m;
  std::sort(order.begin(), order.begin() + n, [&](int x, int y) { return uw[x] != uw[y] ? uw[x] > uw[y] : uj[x] < uj[y]; });
  int keep = std::min(n, kMaxInfluences);
  for (int m = 0; m < keep; ++m) {
    jj[m] = uj[order[m]];
    ww[m] = float(uw[order[m]]);
  }
  prune_influences(jj, ww, d_.influence_limit);
  *j = jj;
  *w = ww;
}

Mode Simplifier::mode(uint32_t a, uint32_t b, uint32_t* fixed) const {
  Kind ka = kind_[a], kb = kind_[b];
  if (ka == Kind::kLocked && kb == Kind::kLocked) return Mode::kIllegal;
  if (ka == Kind::kManifold && kb == Kind::kManifold) return Mode::kFree;
  if (ka == Kind::kManifold) { *fixed = b; return Mode::kFixed; }
  if (kb == Kind::kManifold) { *fixed = a; return Mode::kFixed; }
  // Both constrained: only along a border or seam edge of the matching kind.
  std::vector<uint32_t> faces;
  edge_faces(a, b, &faces);
  bool border_edge = faces.size() == 1;
  bool seam_edge = false;
  if (faces.size() == 2) {
    for (int k = 0; k < 3; ++k)
      for (int m = 0; m < 3; ++m)
        if (fv_[faces[0]][k] == fv_[faces[1]][m] && (fv_[faces[0]][k] == a || fv_[faces[0]][k] == b) &&
            seam_between(fw_[faces[0]][k], fw_[faces[1]][m]))
          seam_edge = true;
  }
  auto along = [&](Kind k) { return (k == Kind::kBorder && border_edge) || (k == Kind::kSeam && seam_edge); };
  if (ka == Kind::kLocked) { *fixed = a; return along(kb) ? Mode::kFixed : Mode::kIllegal; }
  if (kb == Kind::kLocked) { *fixed = b; return along(ka) ? Mode::kFixed : Mode::kIllegal; }
  if (ka != kb) return Mode::kIllegal;
  return along(ka) ? Mode::kSegment : Mode::kIllegal;
}

void Simplifier::edge_faces(uint32_t a, uint32_t b, std::vector<uint32_t>* out) const {
  out->clear();
  for (uint32_t f : vf_[a])
    if (fv_[f][0] == b || fv_[f][1] == b || fv_[f][2] == b) out->push_back(f);
}

// Cost of putting the new vertex at x (weights and skinning follow from x).
void Simplifier::try_point(uint32_t a, uint32_t b, const glm::dvec3& x_in, Place* best) {
  glm::dvec3 x = glm::dvec3(glm::vec3(x_in));  // the stream stores floats: measure what it stores
  double tw = weight_t(a, b, x);
  JointSet j;
  WeightSet w;
  bool exact;
  blend_weights(a, b, tw, &j, &w, &exact);
  double total = 0.0, worst_mean = 0.0;
  for (int p = 0; p < P_; ++p) {
    Affine s = exact ? blend(s_[a * P_ + p], s_[b * P_ + p], tw) : skin_matrix(p, j, w);
    double e = std::max(0.0, qsum_[p].eval(apply(s, x)));
    total = opt_.combine == PoseCombine::kSum ? total + e : std::max(total, e);
    if (qsum_[p].area > 0.0) worst_mean = std::max(worst_mean, e / qsum_[p].area);
  }
  if (total < best->cost) {
    best->cost = total;
    best->x = x;
    best->t_weight = tw;
    best->t_attr = attr_t(a, b, x);
    best->error = float(std::sqrt(worst_mean));
  }
}

// One optimum of sum_p E_p(S_p(w(t)) x) for a fixed t: H x = -g with H = sum A^T M A,
// g = sum A^T (M b + m). The blend of the endpoints' skinning matrices is exact unless pruning
// drops an influence; the cost of the answer is then measured exactly by try_point.
bool Simplifier::solve_joint(uint32_t a, uint32_t b, double t, glm::dvec3* x) const {
  double h[6] = {0, 0, 0, 0, 0, 0};
  glm::dvec3 g(0.0);
  static const int idx[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  for (int p = 0; p < P_; ++p) {
    const Affine s = blend(s_[a * P_ + p], s_[b * P_ + p], t);
    const Quadric& q = qsum_[p];
    const double M[3][3] = {{q.a00, q.a01, q.a02}, {q.a01, q.a11, q.a12}, {q.a02, q.a12, q.a22}};
    const double A[3][3] = {{s.m[0], s.m[1], s.m[2]}, {s.m[4], s.m[5], s.m[6]}, {s.m[8], s.m[9], s.m[10]}};
    const double bb[3] = {s.m[3], s.m[7], s.m[11]};
    double MA[3][3];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) MA[r][c] = M[r][0] * A[0][c] + M[r][1] * A[1][c] + M[r][2] * A[2][c];
    for (int k = 0; k < 6; ++k) {
      int r = idx[k][0], c = idx[k][1];
      h[k] += A[0][r] * MA[0][c] + A[1][r] * MA[1][c] + A[2][r] * MA[2][c];
    }
    double v[3];
    for (int r = 0; r < 3; ++r) v[r] = M[r][0] * bb[0] + M[r][1] * bb[1] + M[r][2] * bb[2];
    v[0] += q.b0;
    v[1] += q.b1;
    v[2] += q.b2;
    for (int c = 0; c < 3; ++c) g[c] += A[0][c] * v[0] + A[1][c] * v[1] + A[2][c] * v[2];
  }
  return solve3(h, g, x);
}

// The paper's placement: per pose, the optimum of that pose's quadric (Eq. 1); the pose with the
// least error wins and its point, mapped back to bind space, is used in every pose.
void Simplifier::solve_per_pose(uint32_t a, uint32_t b, Place* best) {
  int best_pose = -1;
  double best_e = std::numeric_limits<double>::infinity();
  glm::dvec3 best_y(0.0);
  for (int p = 0; p < P_; ++p) {
    const Quadric& q = qsum_[p];
    double h[6] = {q.a00, q.a01, q.a02, q.a11, q.a12, q.a22};
    glm::dvec3 y;
    if (!solve3(h, glm::dvec3(q.b0, q.b1, q.b2), &y)) continue;
    double e = q.eval(y);
    if (e < best_e) {
      best_e = e;
      best_pose = p;
      best_y = y;
    }
  }
  if (best_pose < 0) {
    search_segment(a, b, best);
    return;
  }
  double t = 0.5;
  for (int iter = 0; iter < 2; ++iter) {
    Affine s = blend(s_[a * P_ + best_pose], s_[b * P_ + best_pose], t);
    glm::dmat3 A(s.m[0], s.m[4], s.m[8], s.m[1], s.m[5], s.m[9], s.m[2], s.m[6], s.m[10]);  // column-major
    double det = glm::determinant(A);
    if (!(std::abs(det) > 1e-12)) return;
    glm::dvec3 x = glm::inverse(A) * (best_y - glm::dvec3(s.m[3], s.m[7], s.m[11]));
    if (!std::isfinite(x.x + x.y + x.z)) return;
    try_point(a, b, x, best);
    t = weight_t(a, b, glm::dvec3(glm::vec3(x)));
  }
}

// The best point on segment ab (borders and seams move only along themselves).
void Simplifier::search_segment(uint32_t a, uint32_t b, Place* best) {
  const int kSteps = 4;
  double costs[kSteps + 1];
  for (int i = 0; i <= kSteps; ++i) {
    Place p;
    try_point(a, b, glm::mix(x_[a], x_[b], double(i) / kSteps), &p);
    costs[i] = p.cost;
    if (p.cost < best->cost) *best = p;
  }
  // Refine around the best sample with a parabola through it and its neighbours.
  int i = int(std::min_element(costs, costs + kSteps + 1) - costs);
  if (i == 0 || i == kSteps) return;
  double c0 = costs[i - 1], c1 = costs[i], c2 = costs[i + 1];
  double denom = c0 - 2 * c1 + c2;
  if (!(denom > 0.0)) return;
  double offset = 0.5 * (c0 - c2) / denom;  // in steps, within [-0.5, 0.5]
  try_point(a, b, glm::mix(x_[a], x_[b], (i + offset) / kSteps), best);
}

bool Simplifier::evaluate(uint32_t a, uint32_t b, Place* best) {
  uint32_t fixed = 0;
  Mode m = mode(a, b, &fixed);
  if (m == Mode::kIllegal) return false;
  qsum_.resize(P_);
  for (int p = 0; p < P_; ++p) {
    qsum_[p] = q_[a * P_ + p];
    qsum_[p].add(q_[b * P_ + p]);
  }
  *best = Place{};
  if (m == Mode::kFixed) {
    try_point(a, b, x_[fixed], best);
  } else if (m == Mode::kSegment) {
    search_segment(a, b, best);
  } else {
    if (opt_.placement == Placement::kJoint) {
      glm::dvec3 x;
      if (solve_joint(a, b, 0.5, &x)) {
        try_point(a, b, x, best);
        glm::dvec3 x2;
        if (solve_joint(a, b, weight_t(a, b, glm::dvec3(glm::vec3(x))), &x2)) try_point(a, b, x2, best);
      } else {
        search_segment(a, b, best);
      }
    } else {
      solve_per_pose(a, b, best);
    }
    try_point(a, b, x_[a], best);
    try_point(a, b, x_[b], best);
    try_point(a, b, 0.5 * (x_[a] + x_[b]), best);
  }
  return std::isfinite(best->cost);
}

void Simplifier::neighbours(uint32_t v, std::vector<uint32_t>* out) const {
  out->clear();
  for (uint32_t f : vf_[v])
    for (int k = 0; k < 3; ++k)
      if (fv_[f][k] != v) out->push_back(fv_[f][k]);
  std::sort(out->begin(), out->end());
  out->erase(std::unique(out->begin(), out->end()), out->end());
}

bool Simplifier::legal(uint32_t a, uint32_t b, const Place& place, const JointSet& j, const WeightSet& w) {
  // Link condition: the common neighbours of a and b are exactly the apexes of the faces on ab.
  edge_faces(a, b, &tmp_faces_);
  if (tmp_faces_.empty() || tmp_faces_.size() > 2) return false;
  std::vector<uint32_t> na, nb;
  neighbours(a, &na);
  neighbours(b, &nb);
  std::size_t common = 0;
  for (std::size_t i = 0, k = 0; i < na.size() && k < nb.size();) {
    if (na[i] < nb[k]) ++i;
    else if (na[i] > nb[k]) ++k;
    else { ++common; ++i; ++k; }
  }
  if (common != tmp_faces_.size()) { ++dbg_[0]; return false; }
  // No two faces of the result may share all three vertices (a tetrahedron would fold flat).
  for (uint32_t f : vf_[a]) {
    if (std::find(tmp_faces_.begin(), tmp_faces_.end(), f) != tmp_faces_.end()) continue;
    std::array<uint32_t, 3> fa = fv_[f];
    for (uint32_t& v : fa) v = v == a ? b : v;
    std::sort(fa.begin(), fa.end());
    for (uint32_t g : vf_[b]) {
      std::array<uint32_t, 3> gb = fv_[g];
      std::sort(gb.begin(), gb.end());
      if (fa == gb) { ++dbg_[1]; return false; }
    }
  }

  // Geometry in every pose: no surviving face flips or turns into a needle.
  std::vector<glm::dvec3> yc(P_);
  for (int p = 0; p < P_; ++p) yc[p] = apply(skin_matrix(p, j, w), place.x);
  for (uint32_t v : {a, b})
    for (uint32_t f : vf_[v]) {
      if (std::find(tmp_faces_.begin(), tmp_faces_.end(), f) != tmp_faces_.end()) continue;
      if (v == b) {
        bool has_a = fv_[f][0] == a || fv_[f][1] == a || fv_[f][2] == a;
        if (has_a) continue;
      }
      for (int p = 0; p < P_; ++p) {
        glm::dvec3 before[3], after[3];
        for (int k = 0; k < 3; ++k) {
          before[k] = y_[fv_[f][k] * P_ + p];
          after[k] = (fv_[f][k] == a || fv_[f][k] == b) ? yc[p] : before[k];
        }
        glm::dvec3 n0, n1;
        double q0 = quality(before[0], before[1], before[2], &n0);
        double q1 = quality(after[0], after[1], after[2], &n1);
        if (!(glm::dot(n0, n1) > kMinNormalCos * glm::length(n0) * glm::length(n1))) { ++dbg_[2]; return false; }
        if (q1 < std::min(kMinQuality, q0)) { ++dbg_[3]; return false; }
      }
    }
  return true;
}

void Simplifier::collapse(uint32_t a, uint32_t b, const Place& place) {
  Ecol ecol;
  ecol.error = place.error;
  JointSet j;
  WeightSet w;
  bool exact;
  blend_weights(a, b, place.t_weight, &j, &w, &exact);
  (void)exact;
  uint32_t fixed = b;
  const Mode m = mode(a, b, &fixed);
  const Kind kind = m == Mode::kFree ? Kind::kManifold : kind_[m == Mode::kFixed ? fixed : b];
  edge_faces(a, b, &tmp_faces_);
  ecol.removed_faces = tmp_faces_;

  const glm::vec3 xf = glm::vec3(place.x);
  const bool moved = glm::dvec3(xf) != x_[b] || j != joints_[b] || w != weights_[b];
  auto new_wedge = [&](const FullWedge& like) {
    FullWedge o = like;
    o.position = xf;
    o.joints = j;
    o.weights = w;
    wedges_.push_back(o);
    wedge_vertex_.push_back(b);
    return uint32_t(wedges_.size() - 1);
  };
  std::unordered_map<uint32_t, uint32_t> map;  // retired wedge -> its replacement
  for (uint32_t f : tmp_faces_) {
    uint32_t wa = ~0u, wb = ~0u;
    for (int k = 0; k < 3; ++k) {
      if (fv_[f][k] == a) wa = fw_[f][k];
      if (fv_[f][k] == b) wb = fw_[f][k];
    }
    if (map.count(wa) && map.count(wb)) continue;
    const FullWedge& A = wedges_[wa];
    const FullWedge& B = wedges_[wb];
    float t = float(place.t_attr);
    FullWedge mixed = B;
    mixed.normal = glm::mix(A.normal, B.normal, t);
    float len = glm::length(mixed.normal);
    mixed.normal = len > 0.0f ? mixed.normal / len : B.normal;
    mixed.uv = glm::mix(A.uv, B.uv, t);
    uint32_t c;
    if (!moved && mixed.normal == B.normal && mixed.uv == B.uv)
      c = wb;  // b stays exactly as it was: keep its wedge
    else
      c = new_wedge(mixed);
    map[wa] = c;
    if (c != wb) map[wb] = c;
  }
  // Wedges of a or b away from the edge's faces: copied if the vertex moved.
  for (uint32_t v : {a, b})
    for (uint32_t f : vf_[v])
      for (int k = 0; k < 3; ++k) {
        uint32_t wk = fw_[f][k];
        if (fv_[f][k] != v || map.count(wk)) continue;
        if (v == a || moved) map[wk] = new_wedge(wedges_[wk]);
      }

  for (uint32_t f : tmp_faces_) face_alive_[f] = 0;
  for (uint32_t v : {a, b})
    for (uint32_t f : vf_[v]) {
      if (!face_alive_[f]) continue;
      for (int k = 0; k < 3; ++k) {
        if (fv_[f][k] != a && fv_[f][k] != b) continue;
        auto it = map.find(fw_[f][k]);
        fv_[f][k] = b;
        if (it == map.end()) continue;
        ecol.edits.push_back({f, uint32_t(k), fw_[f][k], it->second});
        fw_[f][k] = it->second;
      }
    }
  for (auto& [from, to] : map) ecol.parents.emplace_back(from, to);
  std::sort(ecol.parents.begin(), ecol.parents.end());

  // Connectivity: b takes a's faces; the removed faces leave every list.
  for (uint32_t f : tmp_faces_)
    for (int k = 0; k < 3; ++k) {
      std::vector<uint32_t>& l = vf_[fv_[f][k]];
      l.erase(std::remove(l.begin(), l.end(), f), l.end());
    }
  {
    std::vector<uint32_t>& la = vf_[a];
    std::vector<uint32_t>& lb = vf_[b];
    la.erase(std::remove_if(la.begin(), la.end(), [&](uint32_t f) { return !face_alive_[f]; }), la.end());
    lb.erase(std::remove_if(lb.begin(), lb.end(), [&](uint32_t f) { return !face_alive_[f]; }), lb.end());
    for (uint32_t f : la)
      if (std::find(lb.begin(), lb.end(), f) == lb.end()) lb.push_back(f);
    la.clear();
  }

  kind_[b] = kind;
  for (int p = 0; p < P_; ++p) q_[b * P_ + p].add(q_[a * P_ + p]);
  x_[b] = glm::dvec3(xf);
  joints_[b] = j;
  weights_[b] = w;
  for (int p = 0; p < P_; ++p) {
    s_[b * P_ + p] = skin_matrix(p, j, w);
    y_[b * P_ + p] = apply(s_[b * P_ + p], x_[b]);
  }
  alive_[a] = 0;
  ++version_[b];
  ++version_[a];
  ecols_.push_back(std::move(ecol));
}

void Simplifier::push_edges(uint32_t v) {
  neighbours(v, &tmp_verts_);
  std::vector<uint32_t> ns = tmp_verts_;
  for (uint32_t n : ns) {
    Place place;
    if (evaluate(v, n, &place)) heap_.push({place.cost, v, n, version_[v], version_[n]});
  }
}

Simplified Simplifier::run() {
  init_mesh();
  classify();
  init_quadrics();
  const std::size_t V = x_.size();
  std::size_t done = 0, limit = opt_.max_collapses;
  std::size_t possible = V;
  // Passes: an edge refused for legality may become legal once its neighbourhood changes, so
  // when the heap runs dry every edge is tried again until a pass collapses nothing.
  for (int pass = 0; pass < 16 && done < limit; ++pass) {
    heap_ = {};
    std::vector<uint32_t> ns;
    for (uint32_t v = 0; v < V; ++v) {
      if (!alive_[v] || vf_[v].empty()) continue;
      neighbours(v, &ns);
      for (uint32_t n : ns) {
        if (n < v) continue;
        Place place;
        if (evaluate(v, n, &place)) heap_.push({place.cost, v, n, version_[v], version_[n]});
      }
    }
    std::size_t before = done;
    while (!heap_.empty() && done < limit) {
      HeapEntry e = heap_.top();
      heap_.pop();
      if (!alive_[e.a] || !alive_[e.b] || version_[e.a] != e.va || version_[e.b] != e.vb) continue;
      Place place;
      if (!evaluate(e.a, e.b, &place)) continue;
      uint32_t a = e.a, b = e.b, fixed = b;
      if (mode(a, b, &fixed) == Mode::kFixed && fixed == a) std::swap(a, b);
      if (a != e.a) {  // keep t relative to the (a, b) order used below
        place.t_attr = 1.0 - place.t_attr;
        place.t_weight = 1.0 - place.t_weight;
      }
      JointSet j;
      WeightSet w;
      bool exact;
      blend_weights(a, b, place.t_weight, &j, &w, &exact);
      if (!legal(a, b, place, j, w)) continue;
      collapse(a, b, place);
      ++done;
      if (opt_.progress && done % 1024 == 0) opt_.progress(done, possible);
      push_edges(b);
    }
    if (getenv("PM_DEBUG")) {
      std::size_t kinds[4] = {};
      for (uint32_t v = 0; v < V; ++v) if (alive_[v] && !vf_[v].empty()) ++kinds[int(kind_[v])];
      fprintf(stderr, "pass %d: done %zu, link %zu dup %zu flip %zu needle %zu; kinds M %zu B %zu S %zu L %zu\n", pass, done, dbg_[0], dbg_[1], dbg_[2], dbg_[3], kinds[0], kinds[1], kinds[2], kinds[3]);
    }
    if (done == before) break;
  }

  Simplified out;
  out.wedges = std::move(wedges_);
  out.face_wedges = fw_;
  out.face_alive = face_alive_;
  out.ecols = std::move(ecols_);
  for (uint32_t v = 0; v < V; ++v) out.locked_vertices += alive_[v] && !vf_[v].empty() && kind_[v] == Kind::kLocked;
  out.non_manifold_faces = non_manifold_faces_;
  return out;
}

}  // namespace

Simplified simplify(const Domain& domain, const PoseJoints& poses, const BuildOptions& options) {
  if (poses.empty()) throw Failure("no training poses");
  Simplifier s(domain, poses, options);
  return s.run();
}

}  // namespace pm::detail
