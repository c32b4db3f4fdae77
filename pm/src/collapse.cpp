// Greedy edge collapses ordered by quadric error summed (or maxed) over several poses.
//
// Each vertex keeps one quadric per training pose, built from its faces in that pose. Collapsing
// (a, b) into c with bind position x and weights w(t) = (1-t) w_a + t w_b puts c at
// y_p = S_p(w) x in pose p, where S_p(w) = sum_j w_j J_pj is affine in x, so the error over all
// poses is quadratic in x for a fixed t (DESIGN.md, Math). Per edge, three 4x4 forms in bind space
// (build_form, from edge_form.h) give that error for any (x, t) in a few dozen flops, whatever the
// pose count.
//
// The pieces: per-edge forms and the candidate search (build_form, place, probe, solve_joint,
// search_segment), legality (mode, legal, legal_alternative), the queue and re-costing (run,
// push_all_edges on every thread, recost_after_collapse: lazy, an edge waits at its old cost),
// and the collapse itself with its wedges (collapse).
//
// Legality: the link condition, no duplicate face, and no surviving face that flips or becomes a
// needle in any training pose. Borders and material boundaries only slide along themselves; uv
// seams may be crossed at a penalty (kSeamPenalty).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <queue>
#include <tuple>
#include <unordered_map>

#include "build_internal.h"
#include "edge_form.h"
#include "parallel.h"

namespace pm::detail {
namespace {

enum class Kind : uint8_t { kManifold, kBorder, kSeam, kLocked };
enum class Mode : uint8_t { kIllegal, kFree, kFixed, kSegment };

constexpr double kBoundaryWeight = 2.0;   // planes that hold borders and material boundaries
constexpr double kMinNormalCos = 0.05;    // a face may turn by up to ~87 degrees in one collapse
constexpr double kMinQuality = 0.02;      // 4 sqrt(3) area / sum of squared edges (1 = equilateral)
// A collapse that breaks a uv seam pays as if it moved the surface around it by sqrt of this
// fraction of the edge's length in every pose (3%), so it waits for the collapses that keep
// every seam at that scale of error.
constexpr double kSeamPenalty = 0.001;
constexpr int kWeightSteps = 8;  // grid of t for WeightRule::kOptimal

const double kRuleT = std::numeric_limits<double>::quiet_NaN();  // t from the weight rule

struct Place {
  double cost = std::numeric_limits<double>::infinity();
  glm::dvec3 x{0.0};
  double t_attr = 0.0;  // interpolation of uv/normal: where x lies between a and b
  double t_weight = 0.0;
  bool breaks_seam = false;  // legal only with uv seams ignored
};

// Candidates live in a side array so the heap moves 16-byte entries only.
struct Candidate {
  Place place;  // kept so the winner is not evaluated twice
  uint32_t a, b, va, vb;
  bool dirty;  // costed before a neighbouring collapse: evaluate again when it reaches the top
};
// Min-heap on cost. Equal costs (flat regions, where every cost is zero) go shortest edge first,
// then the latest first: collapses then spread over the region instead of one vertex eating its
// ever-growing fan (quadratic), and the triangles that are left stay well shaped. (Of the orders
// tried, this one keeps every figure of docs/compare.md within 1%; first-come moves hand's by 1.6%.)
// What costing one edge needs besides the mesh: one per thread, so edges are costed in parallel.
struct EdgeScratch {
  std::vector<Quadric> qsum;  // per pose, the pair's summed quadric
  bool pair_exact = true;     // the pair's union of influences fits the output limit
  bool same_skin = false;     // the endpoints have the same joints and weights
  // The pair's error over all poses as one quadric form in [x;1] for each t (sum combine):
  // E(x, t) = [x;1]^T (K0 + t K1 + t^2 K2) [x;1], exact while no influence is pruned. Entries
  // 00 01 02 03 11 12 13 22 23 33 of symmetric 4x4 matrices.
  bool use_form = false;
  bool form_ready = false;  // k0/k1/k2 hold the current pair's form
  double k0[10], k1[10], k2[10];
};

struct HeapEntry {
  double cost;
  float length2;  // squared bind length: among equal costs the shortest edge goes first
  uint32_t candidate;
  bool operator<(const HeapEntry& o) const {
    if (cost != o.cost) return cost > o.cost;
    if (length2 != o.length2) return length2 > o.length2;
    return candidate < o.candidate;
  }
};
uint64_t edge_key(uint32_t a, uint32_t b) { return (uint64_t(std::min(a, b)) << 32) | std::max(a, b); }

class Simplifier {
 public:
  Simplifier(const Domain& d, const PoseJoints& poses, const BuildOptions& options, const std::vector<glm::dvec3>& morph)
      : d_(d), poses_(poses), opt_(options), P_(int(poses.size())), threads_(thread_count(options.threads)), morph_(morph) {}

  Simplified run();

 private:
  void init_mesh();
  void classify();
  void init_quadrics();
  Affine skin_matrix(int p, const JointSet& j, const WeightSet& w) const;
  // skin_matrix applied after a morph displacement: S [x + d; 1]. d = (1-t) of a + t of b in pose p.
  Affine morphed(Affine s, uint32_t a, uint32_t b, double t, int p) const;
  void blend_weights(uint32_t a, uint32_t b, double t, JointSet* j, WeightSet* w, bool* exact) const;
  double weight_t(uint32_t a, uint32_t b, const glm::dvec3& x) const;
  double weight_t(uint32_t a, uint32_t b, const glm::dvec3& x, WeightRule rule) const;
  double attr_t(uint32_t a, uint32_t b, const glm::dvec3& x) const;
  Mode mode(uint32_t a, uint32_t b, uint32_t* fixed, bool uv) const;
  void edge_faces(uint32_t a, uint32_t b, std::vector<uint32_t>* out) const;
  bool evaluate(EdgeScratch& sc, uint32_t a, uint32_t b, Place* best);
  void place(EdgeScratch& sc, uint32_t a, uint32_t b, Mode m, uint32_t fixed, Place* best);
  void try_point(EdgeScratch& sc, uint32_t a, uint32_t b, const glm::dvec3& x, Place* best, double tw = kRuleT);
  void probe(EdgeScratch& sc, uint32_t a, uint32_t b, const glm::dvec3& x, Place* best, double tw = kRuleT);
  void build_form(EdgeScratch& sc, uint32_t a, uint32_t b);
  void form_at(EdgeScratch& sc, double t, double k[10]) const;
  const std::array<double, 10>& own_form(uint32_t v);
  bool solve_joint(EdgeScratch& sc, uint32_t a, uint32_t b, double t, glm::dvec3* x) const;
  void solve_per_pose(EdgeScratch& sc, uint32_t a, uint32_t b, Place* best);
  void search_segment(EdgeScratch& sc, uint32_t a, uint32_t b, Place* best);
  bool legal(uint32_t a, uint32_t b, const Place& place, const JointSet& j, const WeightSet& w);
  bool legal_alternative(EdgeScratch& sc, uint32_t a, uint32_t b, const Place& refused, Place* out);
  double seam_penalty(EdgeScratch& sc, uint32_t a, uint32_t b) const;
  void collapse(uint32_t a, uint32_t b, const Place& place);
  void push_edges(uint32_t v);
  void push_all_edges();
  void recost_after_collapse(uint32_t b, uint32_t gone, bool b_rekinded);
  void push(const Place& place, uint32_t a, uint32_t b, bool dirty = false) {
    candidates_.push_back({place, a, b, version_[a], version_[b], dirty});
    const glm::dvec3 e = x_[b] - x_[a];
    heap_.push({place.cost, float(glm::dot(e, e)), uint32_t(candidates_.size() - 1)});
    last_cost_[edge_key(a, b)] = place.cost;
  }
  void evaluate_and_push(uint32_t a, uint32_t b) {
    Place place;
    if (evaluate(sc_, a, b, &place)) push(place, a, b);
    else last_cost_.erase(edge_key(a, b));
  }
  void neighbours(uint32_t v, std::vector<uint32_t>* out) const;

  // A discontinuity across which a vertex may not move freely: another primitive (material)
  // always, another uv chart or any other attribute seam (attribute_seam) in strict mode
  // (uv = true). Normals alone may differ across an edge (flat shading, creases) without
  // constraining it.
  bool seam_between(uint32_t w1, uint32_t w2, bool uv) const {
    return w1 != w2 && (wedges_[w1].primitive != wedges_[w2].primitive ||
                        (uv && (wedges_[w1].uv != wedges_[w2].uv ||
                                attribute_seam(d_.attributes, wedges_[w1].attrs, wedges_[w2].attrs))));
  }
  std::pair<Kind, Kind> classify_vertex(uint32_t v) const;

  const Domain& d_;
  const PoseJoints& poses_;
  const BuildOptions& opt_;
  int P_;
  int threads_;
  std::vector<glm::dvec3> morph_;  // vertex * P + p, see simplify(); empty without morph targets

  std::vector<std::array<uint32_t, 3>> fv_, fw_;
  std::vector<uint8_t> face_alive_;
  std::vector<std::vector<uint32_t>> vf_;
  // Kinds with uv seams (strict) and without (geometric). A collapse that only the geometric
  // kinds allow breaks a uv seam: it costs a penalty, so such collapses wait until the cheap
  // seam-keeping ones are done.
  std::vector<Kind> kind_, gkind_;
  std::vector<uint8_t> topo_locked_;  // non-manifold, inconsistently oriented or bow-tie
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
  std::vector<Candidate> candidates_;
  // Per edge, the cost it was last queued at: after a collapse next to it, the edge waits in the
  // queue at that cost (about a lower bound: quadrics only grow) and is costed again only if it
  // gets to the top, instead of at once (many are touched again before they get there).
  std::unordered_map<uint64_t, double> last_cost_;
  bool b_rekinded_ = false;  // the last collapse changed the kind of the vertex it kept
  EdgeScratch sc_;  // for the costing done between collapses
  std::vector<std::array<double, 10>> own_form_;  // per vertex, see own_form()
  std::vector<uint8_t> own_form_ready_;
  std::vector<Ecol> ecols_;
  std::size_t non_manifold_faces_ = 0;

  // scratch
  std::vector<uint32_t> tmp_faces_, tmp_verts_, na_, nb_;
  std::vector<uint32_t> rekinded_;  // neighbours whose kind the last collapse changed
  std::vector<glm::dvec3> yc_;  // the new vertex in every pose, from legal() for collapse()
};

Affine Simplifier::skin_matrix(int p, const JointSet& j, const WeightSet& w) const {
  Affine r{};
  const std::vector<Affine>& joints = poses_[p];
  for (int k = 0; k < d_.influence_limit; ++k) {  // slots past the domain's limit are zero
    if (!(w[k] > 0.0f)) continue;
    const Affine& m = joints[j[k]];
    for (int i = 0; i < 12; ++i) r.m[i] += double(w[k]) * m.m[i];
  }
  return r;
}

Affine Simplifier::morphed(Affine s, uint32_t a, uint32_t b, double t, int p) const {
  if (morph_.empty()) return s;
  const glm::dvec3 d = (1.0 - t) * morph_[a * P_ + p] + t * morph_[b * P_ + p];
  double* m = s.m;
  for (int r = 0; r < 3; ++r) m[4 * r + 3] += m[4 * r] * d.x + m[4 * r + 1] * d.y + m[4 * r + 2] * d.z;
  return s;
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
    o.attrs = w.attrs;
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
  // Non-manifold or inconsistently oriented edges lock their vertices for good.
  std::unordered_map<uint64_t, std::pair<uint32_t, uint32_t>> edges;  // faces, face of the first
  edges.reserve(fv_.size() * 2);
  topo_locked_.assign(V, 0);
  for (uint32_t f = 0; f < fv_.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      uint32_t u = fv_[f][k], v = fv_[f][(k + 1) % 3];
      auto& e = edges[(uint64_t(std::min(u, v)) << 32) | std::max(u, v)];
      if (e.first == 1) {
        const auto& g = fv_[e.second];
        for (int m = 0; m < 3; ++m)
          if (g[m] == u && g[(m + 1) % 3] == v) topo_locked_[u] = topo_locked_[v] = 1;  // same direction
      }
      if (e.first == 0) e.second = f;
      ++e.first;
    }
  for (auto& [key, e] : edges)
    if (e.first > 2) topo_locked_[key >> 32] = topo_locked_[key & 0xffffffffu] = 1;
  // One fan only: faces around v connected through edges at v (a bow-tie vertex is locked).
  std::vector<uint32_t> stack;
  for (uint32_t v = 0; v < V; ++v) {
    const std::vector<uint32_t>& faces = vf_[v];
    if (faces.empty() || topo_locked_[v]) continue;
    std::vector<uint8_t> seen(faces.size(), 0);
    stack.assign(1, 0);
    seen[0] = 1;
    std::size_t reached = 1;
    while (!stack.empty()) {
      uint32_t i = stack.back();
      stack.pop_back();
      for (uint32_t j = 0; j < faces.size(); ++j) {
        if (seen[j]) continue;
        bool shared = false;
        for (int m = 0; m < 3; ++m)
          for (int n = 0; n < 3; ++n)
            shared = shared || (fv_[faces[i]][m] == fv_[faces[j]][n] && fv_[faces[i]][m] != v);
        if (shared) {
          seen[j] = 1;
          ++reached;
          stack.push_back(j);
        }
      }
    }
    if (reached != faces.size()) topo_locked_[v] = 1;
  }
  kind_.resize(V);
  gkind_.resize(V);
  for (uint32_t v = 0; v < V; ++v) {
    std::tie(kind_[v], gkind_[v]) = classify_vertex(v);
  }
  for (uint32_t f = 0; f < fv_.size(); ++f)
    non_manifold_faces_ += topo_locked_[fv_[f][0]] || topo_locked_[fv_[f][1]] || topo_locked_[fv_[f][2]];
}

// Manifold: interior, no seam; Border: on one border chain; Seam: on one seam chain; else Locked.
// Both kinds at once: with uv seams (strict) and without (geometric).
std::pair<Kind, Kind> Simplifier::classify_vertex(uint32_t v) const {
  if (topo_locked_[v] || vf_[v].empty()) return {Kind::kLocked, Kind::kLocked};
  // (neighbour, face, wedge at v, wedge at the neighbour) for both edges of each face at v
  std::array<std::array<uint32_t, 4>, 64> edges;
  std::size_t n = 0;
  for (uint32_t f : vf_[v]) {
    int k = fv_[f][0] == v ? 0 : fv_[f][1] == v ? 1 : 2;
    for (int d : {1, 2}) {
      if (n == edges.size()) return {Kind::kLocked, Kind::kLocked};  // a vertex of degree > 32 stays as it is
      int o = (k + d) % 3;
      edges[n++] = {fv_[f][o], f, fw_[f][k], fw_[f][o]};
    }
  }
  std::sort(edges.begin(), edges.begin() + n);
  int border = 0, seam_uv = 0, seam_geom = 0;
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j < n && edges[j][0] == edges[i][0]) ++j;
    if (j - i == 1) {
      ++border;
    } else if (j - i == 2) {
      for (bool uv : {true, false})
        (uv ? seam_uv : seam_geom) += seam_between(edges[i][2], edges[i + 1][2], uv) ||
                                      seam_between(edges[i][3], edges[i + 1][3], uv);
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

void Simplifier::init_quadrics() {
  const std::size_t V = x_.size();
  q_.assign(V * P_, Quadric{});
  s_.resize(V * P_);
  y_.resize(V * P_);
  parallel_for(V, threads_, [&](std::size_t v, int) {
    for (int p = 0; p < P_; ++p) {
      s_[v * P_ + p] = morphed(skin_matrix(p, joints_[v], weights_[v]), uint32_t(v), uint32_t(v), 0.0, p);
      y_[v * P_ + p] = apply(s_[v * P_ + p], x_[v]);
    }
  });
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
        if (fv_[g][m] == u && seam_between(fw_[g][m], fw_[f][k], false)) return true;
        if (fv_[g][m] == v && seam_between(fw_[g][m], fw_[f][(k + 1) % 3], false)) return true;
      }
    }
    return false;
  };
  std::vector<std::array<bool, 3>> constrained(fv_.size());
  for (uint32_t f = 0; f < fv_.size(); ++f)
    for (int k = 0; k < 3; ++k) constrained[f][k] = is_constrained(f, k);
  // One pose per item: each thread adds to its own poses' quadrics, faces in order.
  parallel_for(std::size_t(P_), threads_, [&](std::size_t pose, int) {
    const int p = int(pose);
    for (uint32_t f = 0; f < fv_.size(); ++f) {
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
        if (!constrained[f][k]) continue;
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
  });
  own_form_.resize(V);
  own_form_ready_.assign(V, 0);
}

// Weight of b in the new vertex's skin weights from where it lands (DESIGN.md: Eq. 2 corrected,
// or as printed). kOptimal picks t itself where it can and falls back to the corrected rule.
double Simplifier::weight_t(uint32_t a, uint32_t b, const glm::dvec3& x, WeightRule rule) const {
  double d1 = glm::length(x - x_[a]), d2 = glm::length(x - x_[b]);
  if (!(d1 + d2 > 0.0)) return 0.5;
  return rule == WeightRule::kPrinted ? d2 / (d1 + d2) : d1 / (d1 + d2);
}

double Simplifier::weight_t(uint32_t a, uint32_t b, const glm::dvec3& x) const {
  return weight_t(a, b, x, opt_.weights);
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
    for (int k = 0; k < d_.influence_limit; ++k) {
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

Mode Simplifier::mode(uint32_t a, uint32_t b, uint32_t* fixed, bool uv) const {
  Kind ka = uv ? kind_[a] : gkind_[a], kb = uv ? kind_[b] : gkind_[b];
  if (ka == Kind::kLocked && kb == Kind::kLocked) return Mode::kIllegal;
  if (ka == Kind::kManifold && kb == Kind::kManifold) return Mode::kFree;
  if (ka == Kind::kManifold) { *fixed = b; return Mode::kFixed; }
  if (kb == Kind::kManifold) { *fixed = a; return Mode::kFixed; }
  // Both constrained: only along a border or seam edge of the matching kind.
  uint32_t faces[2];
  std::size_t count = 0;
  for (uint32_t f : vf_[a])
    if (fv_[f][0] == b || fv_[f][1] == b || fv_[f][2] == b) {
      if (count < 2) faces[count] = f;
      ++count;
    }
  bool border_edge = count == 1;
  bool seam_edge = false;
  if (count == 2) {
    for (int k = 0; k < 3; ++k)
      for (int m = 0; m < 3; ++m)
        if (fv_[faces[0]][k] == fv_[faces[1]][m] && (fv_[faces[0]][k] == a || fv_[faces[0]][k] == b) &&
            seam_between(fw_[faces[0]][k], fw_[faces[1]][m], uv))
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
void Simplifier::try_point(EdgeScratch& sc, uint32_t a, uint32_t b, const glm::dvec3& x_in, Place* best, double tw_in) {
  glm::dvec3 x = glm::dvec3(glm::vec3(x_in));  // the stream stores floats: measure what it stores
  double tw = std::isnan(tw_in) ? weight_t(a, b, x) : tw_in;
  JointSet j;
  WeightSet w;
  bool exact = sc.pair_exact || tw <= 0.0 || tw >= 1.0;
  if (!exact) blend_weights(a, b, tw, &j, &w, &exact);
  double total = 0.0;
  for (int p = 0; p < P_; ++p) {
    Affine s = exact ? blend(s_[a * P_ + p], s_[b * P_ + p], tw) : morphed(skin_matrix(p, j, w), a, b, tw, p);
    double e = std::max(0.0, sc.qsum[p].eval(apply(s, x)));
    total = opt_.combine == PoseCombine::kSum ? total + e : std::max(total, e);
  }
  if (total < best->cost) {
    best->cost = total;
    best->x = x;
    best->t_weight = tw;
  }
}

// Pose p maps bind space to y = T_p [x;1] (T 3x4, the skinning matrix of a or b). The pose's
// error y^T M y + 2 m.y + c pulled back through T is [x;1]^T (T^T M T + linear terms) [x;1];
// for the blend y = (1-t) y_a + t y_b the cross form T_a^T M T_b is symmetrised. Summed over the
// poses and stored as the polynomial K(t) = K0 + t K1 + t^2 K2 (entries 00 01 02 03 11 12 13 22 23 33).
// Pose p maps bind space to y = T_p [x;1] (T 3x4, the skinning matrix of a or b). The pose's
// error y^T M y + 2 m.y + c pulled back through T is [x;1]^T (T^T M T + linear terms) [x;1];
// for the blend y = (1-t) y_a + t y_b the cross form T_a^T M T_b is symmetrised. Summed over the
// poses and stored as the polynomial K(t) = K0 + t K1 + t^2 K2 (entries 00 01 02 03 11 12 13 22 23 33).
// Endpoints with the same weights (about half the edges of a real rig) share T in every pose:
// the form is then the sum of their own forms, whatever the pose count, and t does not matter.
void Simplifier::build_form(EdgeScratch& sc, uint32_t a, uint32_t b) {
  if (sc.same_skin) {
    for (int i = 0; i < 10; ++i) {
      sc.k0[i] = own_form(a)[i] + own_form(b)[i];
      sc.k1[i] = sc.k2[i] = 0.0;
    }
    return;
  }
  double aa[10] = {}, ab[10] = {}, bb[10] = {};
  for (int p = 0; p < P_; ++p) add_pose_forms(sc.qsum[p], s_[a * P_ + p].m, s_[b * P_ + p].m, aa, ab, bb);
  // (1-t)^2 aa + 2t(1-t) ab + t^2 bb
  for (int i = 0; i < 10; ++i) {
    sc.k0[i] = aa[i];
    sc.k1[i] = 2.0 * (ab[i] - aa[i]);
    sc.k2[i] = aa[i] - 2.0 * ab[i] + bb[i];
  }
}

// sum_p T_v^T Q_v T_v: the vertex's own error in bind space, made when first asked for.
const std::array<double, 10>& Simplifier::own_form(uint32_t v) {
  if (own_form_ready_[v]) return own_form_[v];
  double k[10] = {};
  for (int p = 0; p < P_; ++p) add_own_pose_form(q_[v * P_ + p], s_[v * P_ + p].m, k);
  std::copy(k, k + 10, own_form_[v].begin());
  own_form_ready_[v] = 1;
  return own_form_[v];
}

void Simplifier::form_at(EdgeScratch& sc, double t, double k[10]) const {
  for (int i = 0; i < 10; ++i) k[i] = sc.k0[i] + t * (sc.k1[i] + t * sc.k2[i]);
}

// A candidate's cost: from the pair's form when it is valid (the winner is measured exactly
// afterwards), else exactly.
void Simplifier::probe(EdgeScratch& sc, uint32_t a, uint32_t b, const glm::dvec3& x_in, Place* best, double tw_in) {
  if (!sc.use_form) {
    try_point(sc, a, b, x_in, best, tw_in);
    return;
  }
  glm::dvec3 x = glm::dvec3(glm::vec3(x_in));
  double tw = std::isnan(tw_in) ? weight_t(a, b, x) : tw_in;
  double k[10];
  form_at(sc, tw, k);
  double cost = k[0] * x.x * x.x + k[4] * x.y * x.y + k[7] * x.z * x.z + k[9] +
                2.0 * (k[1] * x.x * x.y + k[2] * x.x * x.z + k[5] * x.y * x.z + k[3] * x.x + k[6] * x.y + k[8] * x.z);
  cost = std::max(0.0, cost);
  if (cost < best->cost) {
    best->cost = cost;
    best->x = x;
    best->t_weight = tw;
  }
}

// One optimum of sum_p E_p(S_p(w(t)) x) for a fixed t: H x = -g with H = sum A^T M A,
// g = sum A^T (M b + m). The blend of the endpoints' skinning matrices is exact unless pruning
// drops an influence; the cost of the answer is then measured exactly by try_point.
bool Simplifier::solve_joint(EdgeScratch& sc, uint32_t a, uint32_t b, double t, glm::dvec3* x) const {
  if (sc.use_form) {
    double k[10];
    form_at(sc, t, k);
    const double h[6] = {k[0], k[1], k[2], k[4], k[5], k[7]};
    return solve3(h, glm::dvec3(k[3], k[6], k[8]), x);
  }
  double h[6] = {0, 0, 0, 0, 0, 0};
  glm::dvec3 g(0.0);
  static const int idx[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  for (int p = 0; p < P_; ++p) {
    const Affine s = blend(s_[a * P_ + p], s_[b * P_ + p], t);
    const Quadric& q = sc.qsum[p];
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
void Simplifier::solve_per_pose(EdgeScratch& sc, uint32_t a, uint32_t b, Place* best) {
  int best_pose = -1;
  double best_e = std::numeric_limits<double>::infinity();
  glm::dvec3 best_y(0.0);
  for (int p = 0; p < P_; ++p) {
    const Quadric& q = sc.qsum[p];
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
    search_segment(sc, a, b, best);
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
    try_point(sc, a, b, x, best);
    t = weight_t(a, b, glm::dvec3(glm::vec3(x)));
  }
}

// The best point on segment ab (borders and seams move only along themselves).
void Simplifier::search_segment(EdgeScratch& sc, uint32_t a, uint32_t b, Place* best) {
  const int kSteps = 4;
  double costs[kSteps + 1];
  for (int i = 0; i <= kSteps; ++i) {
    Place p;
    probe(sc, a, b, glm::mix(x_[a], x_[b], double(i) / kSteps), &p);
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
  probe(sc, a, b, glm::mix(x_[a], x_[b], (i + offset) / kSteps), best);
}

bool Simplifier::evaluate(EdgeScratch& sc, uint32_t a, uint32_t b, Place* best) {
  uint32_t fixed_strict = 0, fixed_geom = 0;
  const Mode strict = mode(a, b, &fixed_strict, true);
  const Mode geom = mode(a, b, &fixed_geom, false);  // never more constrained than strict
  if (geom == Mode::kIllegal) return false;
  {
    int n = 0;
    std::array<uint16_t, 2 * kMaxInfluences> u{};
    for (uint32_t v : {a, b})
      for (int k = 0; k < d_.influence_limit; ++k) {
        if (!(weights_[v][k] > 0.0f)) continue;
        int m = 0;
        while (m < n && u[m] != joints_[v][k]) ++m;
        if (m == n) u[n++] = joints_[v][k];
      }
    sc.pair_exact = n <= d_.influence_limit;
    // With morph targets the skinning matrices also carry each vertex's morph offset.
    sc.same_skin = joints_[a] == joints_[b] && weights_[a] == weights_[b] &&
                   (morph_.empty() || std::equal(morph_.begin() + a * P_, morph_.begin() + (a + 1) * P_, morph_.begin() + b * P_));
  }
  sc.qsum.resize(P_);
  for (int p = 0; p < P_; ++p) {
    sc.qsum[p] = q_[a * P_ + p];
    sc.qsum[p].add(q_[b * P_ + p]);
  }
  sc.form_ready = false;  // built by the first placement that needs it
  place(sc, a, b, geom, fixed_geom, best);
  if (strict == geom && (strict != Mode::kFixed || fixed_strict == fixed_geom)) {
    best->t_attr = attr_t(a, b, best->x);
    return std::isfinite(best->cost);
  }
  // The seam-keeping placement, if there is one, against the seam-breaking one plus its penalty.
  if (std::isfinite(best->cost)) {
    best->cost += seam_penalty(sc, a, b);
    best->breaks_seam = true;
  }
  if (strict != Mode::kIllegal) {
    Place keep;
    place(sc, a, b, strict, fixed_strict, &keep);
    if (keep.cost <= best->cost) *best = keep;
  }
  best->t_attr = attr_t(a, b, best->x);
  return std::isfinite(best->cost);
}

// Needs sc.qsum of the pair.
double Simplifier::seam_penalty(EdgeScratch& sc, uint32_t a, uint32_t b) const {
  double area = 0.0;
  for (int p = 0; p < P_; ++p) area += sc.qsum[p].area;
  glm::dvec3 e = x_[b] - x_[a];
  return kSeamPenalty * area * glm::dot(e, e);
}

// When the best placement of a free or sliding collapse is refused (a face would flip or turn
// into a needle in some pose), the cheapest legal one among the endpoints, the midpoint and points
// along the edge, costed exactly.
bool Simplifier::legal_alternative(EdgeScratch& sc, uint32_t a, uint32_t b, const Place& refused, Place* out) {
  uint32_t fixed = 0;
  const Mode m = mode(a, b, &fixed, !refused.breaks_seam);
  if (m != Mode::kFree && m != Mode::kSegment) return false;
  sc.qsum.resize(P_);
  for (int p = 0; p < P_; ++p) {
    sc.qsum[p] = q_[a * P_ + p];
    sc.qsum[p].add(q_[b * P_ + p]);
  }
  const double penalty = refused.breaks_seam ? seam_penalty(sc, a, b) : 0.0;
  std::vector<Place> options;
  for (int i = 0; i <= 8; ++i) {
    Place p;
    try_point(sc, a, b, glm::mix(x_[a], x_[b], i / 8.0), &p);
    if (!std::isfinite(p.cost) || p.x == refused.x) continue;
    p.t_attr = attr_t(a, b, p.x);
    p.cost += penalty;
    p.breaks_seam = refused.breaks_seam;
    options.push_back(p);
  }
  std::sort(options.begin(), options.end(), [](const Place& x, const Place& y) { return x.cost < y.cost; });
  for (const Place& p : options) {
    JointSet j;
    WeightSet w;
    bool exact;
    blend_weights(a, b, p.t_weight, &j, &w, &exact);
    if (legal(a, b, p, j, w)) {
      *out = p;
      return true;
    }
  }
  return false;
}

void Simplifier::place(EdgeScratch& sc, uint32_t a, uint32_t b, Mode m, uint32_t fixed, Place* best) {
  *best = Place{};
  if (m == Mode::kFixed) {
    try_point(sc, a, b, x_[fixed], best);
    return;
  }
  sc.use_form = opt_.combine == PoseCombine::kSum;
  if (sc.use_form && !sc.form_ready) {
    build_form(sc, a, b);
    sc.form_ready = true;
  }
  if (m == Mode::kSegment) {
    search_segment(sc, a, b, best);
  } else {
    if (opt_.placement == Placement::kJoint) {
      glm::dvec3 x;
      bool solved = false;
      // Fixed point of t -> x(t) -> t(x) for a distance rule: the weights follow the position.
      auto fixed_points = [&](WeightRule rule) {
        double t = 0.5;
        for (int iter = 0; iter < 3 && solve_joint(sc, a, b, t, &x); ++iter) {
          solved = true;
          t = weight_t(a, b, glm::dvec3(glm::vec3(x)), rule);
          probe(sc, a, b, x, best, t);
        }
      };
      if (opt_.weights == WeightRule::kOptimal && sc.use_form) {
        // t is free: the optimum x(t) on a grid of t, and both distance rules' fixed points.
        // With the same weights at both ends t changes nothing: one solve gives the answer.
        for (int i = 0; i <= (sc.same_skin ? 0 : kWeightSteps); ++i) {
          double t = double(i) / kWeightSteps;
          if (solve_joint(sc, a, b, t, &x)) {
            solved = true;
            probe(sc, a, b, x, best, t);
          }
        }
        if (!sc.same_skin) {
          fixed_points(WeightRule::kBarycentric);
          fixed_points(WeightRule::kPrinted);
        }
      } else {
        fixed_points(opt_.weights);
      }
      if (!solved || sc.use_form) search_segment(sc, a, b, best);
    } else {
      solve_per_pose(sc, a, b, best);
    }
    probe(sc, a, b, x_[a], best);
    probe(sc, a, b, x_[b], best);
    probe(sc, a, b, 0.5 * (x_[a] + x_[b]), best);
  }
  if (sc.use_form && !sc.pair_exact && std::isfinite(best->cost)) {
    // Pruning made the form approximate: measure the winner exactly.
    glm::dvec3 x = best->x;
    double tw = best->t_weight;
    *best = Place{};
    sc.use_form = false;
    try_point(sc, a, b, x, best, tw);
  }
  sc.use_form = false;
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
  std::vector<uint32_t>& na = na_;
  std::vector<uint32_t>& nb = nb_;
  neighbours(a, &na);
  neighbours(b, &nb);
  std::size_t common = 0;
  for (std::size_t i = 0, k = 0; i < na.size() && k < nb.size();) {
    if (na[i] < nb[k]) ++i;
    else if (na[i] > nb[k]) ++k;
    else { ++common; ++i; ++k; }
  }
  if (common != tmp_faces_.size()) return false;
  // No two faces of the result may share all three vertices (a tetrahedron would fold flat).
  for (uint32_t f : vf_[a]) {
    if (std::find(tmp_faces_.begin(), tmp_faces_.end(), f) != tmp_faces_.end()) continue;
    std::array<uint32_t, 3> fa = fv_[f];
    for (uint32_t& v : fa) v = v == a ? b : v;
    std::sort(fa.begin(), fa.end());
    for (uint32_t g : vf_[b]) {
      std::array<uint32_t, 3> gb = fv_[g];
      std::sort(gb.begin(), gb.end());
      if (fa == gb) return false;
    }
  }

  // Geometry in every pose: no surviving face flips or turns into a needle.
  std::vector<glm::dvec3>& yc = yc_;
  yc.resize(P_);
  for (int p = 0; p < P_; ++p) yc[p] = apply(morphed(skin_matrix(p, j, w), a, b, place.t_attr, p), place.x);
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
        const glm::dvec3 n0 = glm::cross(before[1] - before[0], before[2] - before[0]);
        glm::dvec3 n1;
        const double q1 = quality2(after[0], after[1], after[2], &n1);
        const double d = glm::dot(n0, n1);
        if (!(d > 0.0 && d * d > kMinNormalCos * kMinNormalCos * glm::dot(n0, n0) * glm::dot(n1, n1))) return false;
        // A needle is refused unless the face was already one and gets no worse.
        if (q1 < kMinQuality * kMinQuality && q1 < quality2(before[0], before[1], before[2], &n1)) return false;
      }
    }
  return true;
}

// Precondition: legal(a, b, place, ...) just passed (it leaves the new vertex's poses in yc_).
void Simplifier::collapse(uint32_t a, uint32_t b, const Place& place) {
  Ecol ecol;
  // Recorded error: the worst pose's mean squared distance to the planes, as a distance.
  double worst = 0.0;
  for (int p = 0; p < P_; ++p) {
    Quadric q = q_[a * P_ + p];
    q.add(q_[b * P_ + p]);
    if (q.area > 0.0) worst = std::max(worst, std::max(0.0, q.eval(yc_[p])) / q.area);
  }
  ecol.error = float(std::sqrt(worst));
  JointSet j;
  WeightSet w;
  bool exact;
  blend_weights(a, b, place.t_weight, &j, &w, &exact);
  (void)exact;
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
    // Wedge creation: the pair's corners on this face merge into one wedge, attributes lerped
    // with t (where x lies between a and b); new_wedge() above gives it the new position and skin.
    const FullWedge& A = wedges_[wa];
    const FullWedge& B = wedges_[wb];
    float t = float(place.t_attr);
    FullWedge mixed = B;
    mixed.normal = glm::mix(A.normal, B.normal, t);
    float len = glm::length(mixed.normal);
    mixed.normal = len > 0.0f ? mixed.normal / len : B.normal;
    mixed.uv = glm::mix(A.uv, B.uv, t);
    if (!d_.attributes.empty()) mixed.attrs = mix_attributes(d_.attributes, A.attrs, B.attrs, t, mixed.normal);
    uint32_t c;
    if (!moved && mixed.normal == B.normal && mixed.uv == B.uv && mixed.attrs == B.attrs)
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
  // Parents for geomorphs must be wedges the coarser mesh draws. A replacement no surviving face
  // uses (its pair's faces were all removed, as with flat shading) gives way to a wedge of the
  // new vertex that is drawn; an apex wedge that only a removed face used leaves without moving,
  // and its parent is a drawn wedge of the same vertex. The same primitive's is preferred. Where
  // the vertex keeps no face (a small closed piece collapsed away) the wedge is its own parent:
  // the piece appears without a blend.
  auto drawn_at = [&](uint32_t v, uint32_t like, bool* used) {
    uint32_t sub = ~0u;
    *used = false;
    for (uint32_t g : vf_[v])
      for (int m = 0; m < 3; ++m) {
        if (fv_[g][m] != v) continue;
        const uint32_t w = fw_[g][m];
        *used = *used || w == like;
        if (sub == ~0u || (wedges_[w].primitive == wedges_[like].primitive && wedges_[sub].primitive != wedges_[like].primitive))
          sub = w;
      }
    return sub;
  };
  for (auto& [from, to] : map) {
    bool used;
    uint32_t sub = drawn_at(b, to, &used);
    ecol.parents.emplace_back(from, used ? to : sub != ~0u ? sub : from);
  }
  for (uint32_t f : tmp_faces_)
    for (int k = 0; k < 3; ++k) {
      const uint32_t wo = fw_[f][k];
      if (map.count(wo)) continue;
      const uint32_t o = fv_[f][k] == a ? b : fv_[f][k];  // a's corners now sit on b
      bool used;
      uint32_t sub = drawn_at(o, wo, &used);
      if (!used) ecol.parents.emplace_back(wo, sub != ~0u ? sub : wo);
    }
  std::sort(ecol.parents.begin(), ecol.parents.end());
  ecol.parents.erase(std::unique(ecol.parents.begin(), ecol.parents.end()), ecol.parents.end());

  for (int p = 0; p < P_; ++p) q_[b * P_ + p].add(q_[a * P_ + p]);
  x_[b] = glm::dvec3(xf);
  joints_[b] = j;
  weights_[b] = w;
  for (int p = 0; p < P_; ++p) {
    s_[b * P_ + p] = morphed(skin_matrix(p, j, w), a, b, place.t_attr, p);
    if (!morph_.empty()) morph_[b * P_ + p] = (1.0 - place.t_attr) * morph_[a * P_ + p] + place.t_attr * morph_[b * P_ + p];
    y_[b * P_ + p] = yc_[p];
  }
  own_form_ready_[b] = 0;
  alive_[a] = 0;
  ++version_[b];
  ++version_[a];
  // Kinds around the new vertex can change (a seam broken, a border shortened): classify again.
  neighbours(b, &tmp_verts_);
  tmp_verts_.push_back(b);
  rekinded_.clear();
  b_rekinded_ = false;
  for (uint32_t v : tmp_verts_) {
    const auto [k, g] = classify_vertex(v);
    if (v == b) b_rekinded_ = k != kind_[v] || g != gkind_[v];
    if (v != b && (k != kind_[v] || g != gkind_[v])) {
      ++version_[v];  // its queued edges were costed under the old kind
      rekinded_.push_back(v);
    }
    kind_[v] = k;
    gkind_[v] = g;
  }
  ecols_.push_back(std::move(ecol));
}

void Simplifier::push_edges(uint32_t v) {
  neighbours(v, &tmp_verts_);
  std::vector<uint32_t> ns = tmp_verts_;
  for (uint32_t n : ns) evaluate_and_push(v, n);
}

// The edges around b after `gone` collapsed into it. One whose kinds stayed and that was queued
// before (as (b, n) or (gone, n)) waits at the lower of its old costs, marked dirty (the higher
// is not a safe bound: it delays collapses that got cheaper, 8% worse on Fox at 10%); the others (new kinds can
// lower a cost: a seam broken frees a vertex) are costed now.
void Simplifier::recost_after_collapse(uint32_t b, uint32_t gone, bool b_rekinded) {
  neighbours(b, &tmp_verts_);
  std::vector<uint32_t> ns = tmp_verts_;
  for (uint32_t n : ns) {
    double bound = -1.0;
    for (uint64_t key : {edge_key(b, n), edge_key(gone, n)}) {
      auto it = last_cost_.find(key);
      if (it != last_cost_.end()) bound = bound < 0.0 ? it->second : std::min(bound, it->second);
    }
    last_cost_.erase(edge_key(gone, n));
    if (std::find(rekinded_.begin(), rekinded_.end(), n) != rekinded_.end()) continue;  // push_edges(n)
    if (b_rekinded) bound = -1.0;
    if (bound >= 0.0) {
      Place p;
      p.cost = bound;
      push(p, b, n, true);
    } else {
      evaluate_and_push(b, n);
    }
  }
}

// Every edge costed, on every thread (each edge into its own slot), then queued in edge order:
// the queue is the same whatever the thread count.
void Simplifier::push_all_edges() {
  const std::size_t V = x_.size();
  std::vector<std::pair<uint32_t, uint32_t>> edges;
  std::vector<uint32_t> ns;
  for (uint32_t v = 0; v < V; ++v) {
    if (!alive_[v] || vf_[v].empty()) continue;
    neighbours(v, &ns);
    for (uint32_t n : ns)
      if (n > v) edges.emplace_back(v, n);
  }
  // Own forms are made lazily; made here first so the threads only read them.
  parallel_for(V, threads_, [&](std::size_t v, int) {
    if (alive_[v] && !vf_[v].empty()) own_form(uint32_t(v));
  });
  std::vector<Place> places(edges.size());
  std::vector<uint8_t> ok(edges.size());
  std::vector<EdgeScratch> scratch(threads_);
  parallel_for(edges.size(), threads_, [&](std::size_t i, int worker) {
    ok[i] = evaluate(scratch[worker], edges[i].first, edges[i].second, &places[i]);
  });
  for (std::size_t i = 0; i < edges.size(); ++i)
    if (ok[i]) push(places[i], edges[i].first, edges[i].second);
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
    candidates_.clear();
    last_cost_.clear();
    push_all_edges();
    std::size_t before = done;
    while (!heap_.empty() && done < limit) {
      const Candidate e = candidates_[heap_.top().candidate];
      heap_.pop();
      if (!alive_[e.a] || !alive_[e.b] || version_[e.a] != e.va || version_[e.b] != e.vb) continue;
      if (e.dirty) {
        evaluate_and_push(e.a, e.b);
        continue;
      }
      Place place = e.place;
      uint32_t a = e.a, b = e.b, fixed = b;
      if (mode(a, b, &fixed, !place.breaks_seam) == Mode::kFixed && fixed == a) std::swap(a, b);
      if (a != e.a) {  // keep t relative to the (a, b) order used below
        place.t_attr = 1.0 - place.t_attr;
        place.t_weight = 1.0 - place.t_weight;
      }
      JointSet j;
      WeightSet w;
      bool exact;
      blend_weights(a, b, place.t_weight, &j, &w, &exact);
      if (!legal(a, b, place, j, w)) {
        Place alt;
        if (a == e.a && legal_alternative(sc_, a, b, place, &alt)) push(alt, a, b);
        continue;
      }
      collapse(a, b, place);
      ++done;
      if (opt_.progress && done % 1024 == 0) opt_.progress(done, possible);
      recost_after_collapse(b, a, b_rekinded_);
      for (uint32_t v : std::vector<uint32_t>(rekinded_)) push_edges(v);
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

Simplified simplify(const Domain& domain, const PoseJoints& poses, const BuildOptions& options,
                    const std::vector<glm::dvec3>& morph) {
  if (poses.empty()) throw Failure("no training poses");
  if (!morph.empty() && morph.size() != domain.positions.size() * poses.size())
    throw Failure("morph displacements: " + std::to_string(morph.size()) + " for " +
                  std::to_string(domain.positions.size()) + " vertices in " + std::to_string(poses.size()) + " poses");
  Simplifier s(domain, poses, options, morph);
  return s.run();
}

}  // namespace pm::detail
