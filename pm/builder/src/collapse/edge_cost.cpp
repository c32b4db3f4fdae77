// Per-edge forms and the candidate search: where the new vertex of a collapse goes, with which
// weights, and what it costs (see simplifier.h).
#include <algorithm>
#include <cmath>

#include "../edge_form.h"
#include "simplifier.h"

namespace pm::detail {

namespace {

// Weight of b in the new vertex's skin weights from where it lands (DESIGN.md: Eq. 2 corrected,
// or as printed). kOptimal picks t itself where it can and falls back to the corrected rule.
double weight_t(const CollapseMesh& m, uint32_t a, uint32_t b, const glm::dvec3& x, WeightRule rule) {
  double d1 = glm::length(x - m.x[a]), d2 = glm::length(x - m.x[b]);
  if (!(d1 + d2 > 0.0)) return 0.5;
  return rule == WeightRule::kPrinted ? d2 / (d1 + d2) : d1 / (d1 + d2);
}

double weight_t(const Costing& c, uint32_t a, uint32_t b, const glm::dvec3& x) {
  return weight_t(c.m, a, b, x, c.opt.weights);
}

}  // namespace

double attr_t(const CollapseMesh& m, uint32_t a, uint32_t b, const glm::dvec3& x) {
  return weight_t(m, a, b, x, WeightRule::kBarycentric);
}

// w = (1-t) w_a + t w_b pruned to the output's influence limit. `exact` tells whether no
// influence was pruned, so that S(w) is exactly the blend of the endpoints' skinning matrices.
void blend_weights(const CollapseMesh& m, uint32_t a, uint32_t b, double t, JointSet* j, WeightSet* w, bool* exact) {
  if (t <= 0.0 || t >= 1.0) {  // an endpoint's weights, bit for bit
    *j = t <= 0.0 ? m.joints[a] : m.joints[b];
    *w = t <= 0.0 ? m.weights[a] : m.weights[b];
    *exact = true;
    return;
  }
  const int limit = m.domain->influence_limit;
  JointSet jj{};
  WeightSet ww{};
  std::array<uint16_t, 2 * kMaxInfluences> uj{};
  std::array<double, 2 * kMaxInfluences> uw{};
  int n = 0;
  auto add = [&](const JointSet& js, const WeightSet& ws, double f) {
    for (int k = 0; k < limit; ++k) {
      if (!(ws[k] > 0.0f) || f <= 0.0) continue;
      int i = 0;
      while (i < n && uj[i] != js[k]) ++i;
      if (i == n) {
        uj[n] = js[k];
        uw[n++] = 0.0;
      }
      uw[i] += f * ws[k];
    }
  };
  add(m.joints[a], m.weights[a], 1.0 - t);
  add(m.joints[b], m.weights[b], t);
  *exact = n <= limit;
  // Largest first; a stable pick of at most kMaxInfluences before the real pruning.
  std::array<int, 2 * kMaxInfluences> order{};
  for (int i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.begin() + n, [&](int x, int y) { return uw[x] != uw[y] ? uw[x] > uw[y] : uj[x] < uj[y]; });
  int keep = std::min(n, kMaxInfluences);
  for (int i = 0; i < keep; ++i) {
    jj[i] = uj[order[i]];
    ww[i] = float(uw[order[i]]);
  }
  prune_influences(jj, ww, limit);
  *j = jj;
  *w = ww;
}

namespace {

// The scratch's slot for vertex v (the pair's other end, if any, in slot `taken`), emptied if
// it held another vertex or an older version (a collapse into v bumps its version).
EdgeScratch::VertexSlot& slot_of(const Costing& c, uint32_t v, uint32_t* index, uint32_t taken = ~0u) {
  const uint32_t n = EdgeScratch::kSlots;
  *index = v % n != taken ? v % n : n;
  EdgeScratch::VertexSlot& s = c.sc.slots[*index];
  if (s.vertex != v || s.version != c.m.version[v]) {
    s.vertex = v;
    s.version = c.m.version[v];
    s.has_skins = s.has_quadrics = false;
  }
  return s;
}

const Affine* skins_in(const Costing& c, uint32_t v, EdgeScratch::VertexSlot& s) {
  if (!s.has_skins) {
    s.skins.resize(c.pq.P);
    for (int p = 0; p < c.pq.P; ++p) s.skins[p] = vertex_skin(c.m, c.pq, v, p);
    s.has_skins = true;
  }
  return s.skins.data();
}

const Quadric* quadrics_in(const Costing& c, uint32_t v, EdgeScratch::VertexSlot& s) {
  if (!s.has_quadrics) {
    s.quadrics.resize(c.pq.P);
    for (int p = 0; p < c.pq.P; ++p) s.quadrics[p] = world_quadric(c.pq, v, p);
    s.has_quadrics = true;
  }
  return s.quadrics.data();
}

void pair_skins(const Costing& c, uint32_t a, uint32_t b) {
  uint32_t ia, ib;
  c.sc.skin_a = skins_in(c, a, slot_of(c, a, &ia));
  c.sc.skin_b = skins_in(c, b, slot_of(c, b, &ib, ia));
}

}  // namespace

// Starts costing the pair (a, b): whether its influences fit the output and whether its ends
// share one skin (its summed quadrics: pair_quadrics; its skins: pair_skins).
void begin_pair(const Costing& c, uint32_t a, uint32_t b) {
  const CollapseMesh& m = c.m;
  EdgeScratch& sc = c.sc;
  int n = 0;
  std::array<uint16_t, 2 * kMaxInfluences> u{};
  for (uint32_t v : {a, b})
    for (int k = 0; k < m.domain->influence_limit; ++k) {
      if (!(m.weights[v][k] > 0.0f)) continue;
      int i = 0;
      while (i < n && u[i] != m.joints[v][k]) ++i;
      if (i == n) u[n++] = m.joints[v][k];
    }
  sc.pair_exact = n <= m.domain->influence_limit;
  sc.same_skin = same_skin(m, c.pq, a, b);
  sc.form_ready = false;  // built by the first placement that needs it
  sc.qsum_ready = false;  // made by the first step that needs it (pair_quadrics)
}

// The pair's summed quadric in every pose, in world coordinates. Edges whose ends share one skin
// take their form from the ends' own forms and mostly never need it.
void pair_quadrics(const Costing& c, uint32_t a, uint32_t b) {
  EdgeScratch& sc = c.sc;
  if (sc.qsum_ready) return;
  uint32_t ia, ib;
  const Quadric* qa = quadrics_in(c, a, slot_of(c, a, &ia));
  const Quadric* qb = quadrics_in(c, b, slot_of(c, b, &ib, ia));
  sc.qsum.resize(c.pq.P);
  for (int p = 0; p < c.pq.P; ++p) {
    sc.qsum[p] = qa[p];
    sc.qsum[p].add(qb[p]);
  }
  sc.qsum_ready = true;
}

// A collapse that breaks a uv seam pays as if it moved the surface around it by sqrt of this
// fraction of the edge's length in every pose (3%), so it waits for the collapses that keep
// every seam at that scale of error.
constexpr double kSeamPenalty = 0.001;

double seam_penalty(const Costing& c, uint32_t a, uint32_t b) {
  pair_quadrics(c, a, b);
  double area = 0.0;
  for (int p = 0; p < c.pq.P; ++p) area += c.sc.qsum[p].area;
  glm::dvec3 e = c.m.x[b] - c.m.x[a];
  return kSeamPenalty * area * glm::dot(e, e);
}

// Cost of putting the new vertex at x (weights and skinning follow from x).
void try_point(const Costing& c, uint32_t a, uint32_t b, const glm::dvec3& x_in, Place* best, double tw_in) {
  EdgeScratch& sc = c.sc;
  glm::dvec3 x = to_stored(x_in);  // the stream stores floats: measure what it stores
  double tw = std::isnan(tw_in) ? weight_t(c, a, b, x) : tw_in;
  JointSet j;
  WeightSet w;
  // With morph targets the new vertex's displacement blends at t_attr (as collapse() stores it
  // and legal() checks it), not with the weights, so the endpoints' morphed skins do not blend.
  const bool morphs = !c.pq.morph.empty();
  bool exact = !morphs && (sc.pair_exact || tw <= 0.0 || tw >= 1.0);
  if (!exact) blend_weights(c.m, a, b, tw, &j, &w, &exact);
  exact = exact && !morphs;
  if (exact) pair_skins(c, a, b);
  const double tm = morphs ? attr_t(c.m, a, b, x) : tw;
  pair_quadrics(c, a, b);
  double total = 0.0;
  for (int p = 0; p < c.pq.P; ++p) {
    Affine s = exact ? blend(sc.skin_a[p], sc.skin_b[p], tw)
                     : morphed(c.pq, skin_matrix(c.m, c.pq, p, j, w), a, b, tm, p);
    double e = std::max(0.0, sc.qsum[p].eval(apply(s, x)));
    total = c.opt.combine == PoseCombine::kSum ? total + e : std::max(total, e);
  }
  if (total < best->cost) {
    best->cost = total;
    best->x = x;
    best->t_weight = tw;
  }
}

namespace {

// Pose p maps bind space to y = T_p [x;1] (T 3x4, the skinning matrix of a or b). The pose's
// error y^T M y + 2 m.y + c pulled back through T is [x;1]^T (T^T M T + linear terms) [x;1];
// for the blend y = (1-t) y_a + t y_b the cross form T_a^T M T_b is symmetrised. Summed over the
// poses and stored as the polynomial K(t) = K0 + t K1 + t^2 K2 (entries 00 01 02 03 11 12 13 22 23 33).
// Endpoints with the same weights (about half the edges of a real rig) share T in every pose:
// the form is then the sum of their own forms, whatever the pose count, and t does not matter.
void build_form(const Costing& c, uint32_t a, uint32_t b) {
  EdgeScratch& sc = c.sc;
  if (sc.same_skin) {
    const std::array<double, 10>& fa = own_form(c.m, c.pq, a);
    const std::array<double, 10>& fb = own_form(c.m, c.pq, b);
    for (int i = 0; i < 10; ++i) {
      sc.k0[i] = fa[i] + fb[i];
      sc.k1[i] = sc.k2[i] = 0.0;
    }
    return;
  }
  pair_skins(c, a, b);
  pair_quadrics(c, a, b);
  double aa[10], ab[10], bb[10];
  edge_forms(c.pq.P, sc.qsum.data(), sc.skin_a, sc.skin_b, aa, ab, bb);
  // (1-t)^2 aa + 2t(1-t) ab + t^2 bb
  for (int i = 0; i < 10; ++i) {
    sc.k0[i] = aa[i];
    sc.k1[i] = 2.0 * (ab[i] - aa[i]);
    sc.k2[i] = aa[i] - 2.0 * ab[i] + bb[i];
  }
}

// A candidate's cost: from the pair's form when it is valid (the winner is measured exactly
// afterwards), else exactly.
void probe(const Costing& c, uint32_t a, uint32_t b, const glm::dvec3& x_in, Place* best, double tw_in = kRuleT) {
  const EdgeScratch& sc = c.sc;
  if (!sc.use_form) {
    try_point(c, a, b, x_in, best, tw_in);
    return;
  }
  glm::dvec3 x = to_stored(x_in);
  double tw = std::isnan(tw_in) ? weight_t(c, a, b, x) : tw_in;
  double k[10];
  form_at(sc.k0, sc.k1, sc.k2, tw, k);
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
bool solve_joint(const Costing& c, uint32_t a, uint32_t b, double t, glm::dvec3* x) {
  const EdgeScratch& sc = c.sc;
  if (sc.use_form) {
    double k[10];
    form_at(sc.k0, sc.k1, sc.k2, t, k);
    const double h[6] = {k[0], k[1], k[2], k[4], k[5], k[7]};
    return solve3(h, glm::dvec3(k[3], k[6], k[8]), x);
  }
  pair_skins(c, a, b);
  pair_quadrics(c, a, b);
  double h[6] = {0, 0, 0, 0, 0, 0};
  glm::dvec3 g(0.0);
  static const int idx[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
  for (int p = 0; p < c.pq.P; ++p) {
    const Affine s = blend(sc.skin_a[p], sc.skin_b[p], t);
    const Quadric& q = sc.qsum[p];
    const double M[3][3] = {{q.a00, q.a01, q.a02}, {q.a01, q.a11, q.a12}, {q.a02, q.a12, q.a22}};
    const double A[3][3] = {{s.m[0], s.m[1], s.m[2]}, {s.m[4], s.m[5], s.m[6]}, {s.m[8], s.m[9], s.m[10]}};
    const double bb[3] = {s.m[3], s.m[7], s.m[11]};
    double MA[3][3];
    for (int r = 0; r < 3; ++r)
      for (int col = 0; col < 3; ++col) MA[r][col] = M[r][0] * A[0][col] + M[r][1] * A[1][col] + M[r][2] * A[2][col];
    for (int k = 0; k < 6; ++k) {
      int r = idx[k][0], col = idx[k][1];
      h[k] += A[0][r] * MA[0][col] + A[1][r] * MA[1][col] + A[2][r] * MA[2][col];
    }
    double v[3];
    for (int r = 0; r < 3; ++r) v[r] = M[r][0] * bb[0] + M[r][1] * bb[1] + M[r][2] * bb[2];
    v[0] += q.b0;
    v[1] += q.b1;
    v[2] += q.b2;
    for (int col = 0; col < 3; ++col) g[col] += A[0][col] * v[0] + A[1][col] * v[1] + A[2][col] * v[2];
  }
  return solve3(h, g, x);
}

// The best point on segment ab (borders and seams move only along themselves).
void search_segment(const Costing& c, uint32_t a, uint32_t b, Place* best) {
  const int kSteps = 4;
  const std::vector<glm::dvec3>& xs = c.m.x;
  double costs[kSteps + 1];
  for (int i = 0; i <= kSteps; ++i) {
    Place p;
    probe(c, a, b, glm::mix(xs[a], xs[b], double(i) / kSteps), &p);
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
  probe(c, a, b, glm::mix(xs[a], xs[b], (i + offset) / kSteps), best);
}

// The paper's placement: per pose, the optimum of that pose's quadric (Eq. 1); the pose with the
// least error wins and its point, mapped back to bind space, is used in every pose.
void solve_per_pose(const Costing& c, uint32_t a, uint32_t b, Place* best) {
  const EdgeScratch& sc = c.sc;
  pair_quadrics(c, a, b);
  int best_pose = -1;
  double best_e = std::numeric_limits<double>::infinity();
  glm::dvec3 best_y(0.0);
  for (int p = 0; p < c.pq.P; ++p) {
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
    search_segment(c, a, b, best);
    return;
  }
  pair_skins(c, a, b);
  double t = 0.5;
  for (int iter = 0; iter < 2; ++iter) {
    Affine s = blend(sc.skin_a[best_pose], sc.skin_b[best_pose], t);
    glm::dmat3 A(s.m[0], s.m[4], s.m[8], s.m[1], s.m[5], s.m[9], s.m[2], s.m[6], s.m[10]);  // column-major
    double det = glm::determinant(A);
    if (!(std::abs(det) > 1e-12)) return;
    glm::dvec3 x = glm::inverse(A) * (best_y - glm::dvec3(s.m[3], s.m[7], s.m[11]));
    if (!std::isfinite(x.x + x.y + x.z)) return;
    try_point(c, a, b, x, best);
    t = weight_t(c, a, b, to_stored(x));
  }
}

constexpr int kWeightSteps = 8;  // grid of t for WeightRule::kOptimal, refined by a parabola

// The joint placement of a free collapse: the optimum x(t) over all poses, t free (kOptimal) or
// from a distance rule; the segment's best point when nothing solved. With t free, refining t
// by a parabola replaces the distance rules' fixed points as candidates (6 solves fewer, and the
// corpus gate's mean 0.9858 instead of 0.9967), and points on the segment are not tried: they
// almost never beat x(t) (BCN_Epileptic's output is the same bytes without them).
void search_joint(const Costing& c, uint32_t a, uint32_t b, Place* best) {
  const EdgeScratch& sc = c.sc;
  glm::dvec3 x;
  bool solved = false;
  // Fixed point of t -> x(t) -> t(x) for a distance rule: the weights follow the position.
  auto fixed_points = [&](WeightRule rule) {
    double t = 0.5;
    for (int iter = 0; iter < 3 && solve_joint(c, a, b, t, &x); ++iter) {
      solved = true;
      t = weight_t(c.m, a, b, to_stored(x), rule);
      probe(c, a, b, x, best, t);
    }
  };
  if (c.opt.weights == WeightRule::kOptimal && sc.use_form) {
    // t is free: the optimum x(t) on a grid of t, then at the vertex of the parabola through the
    // grid's best cost and its neighbours (the cost of x(t) is smooth in t). With the same weights
    // at both ends t changes nothing: one solve gives the answer.
    double costs[kWeightSteps + 1];
    for (int i = 0; i <= (sc.same_skin ? 0 : kWeightSteps); ++i) {
      const double t = double(i) / kWeightSteps;
      Place p;
      if (solve_joint(c, a, b, t, &x)) {
        solved = true;
        probe(c, a, b, x, &p, t);
      }
      costs[i] = p.cost;
      if (p.cost < best->cost) *best = p;
    }
    const int i = sc.same_skin ? 0 : int(std::min_element(costs, costs + kWeightSteps + 1) - costs);
    if (i > 0 && i < kWeightSteps) {
      const double c0 = costs[i - 1], c1 = costs[i], c2 = costs[i + 1], denom = c0 - 2.0 * c1 + c2;
      const double t = (i + 0.5 * (c0 - c2) / denom) / kWeightSteps;
      if (denom > 0.0 && std::isfinite(denom) && solve_joint(c, a, b, t, &x)) probe(c, a, b, x, best, t);
    }
  } else {
    fixed_points(c.opt.weights);
  }
  if (!solved) search_segment(c, a, b, best);
}

// The best placement in one mode (`fixed`: the end a kFixed collapse keeps).
void place(const Costing& c, uint32_t a, uint32_t b, Mode how, uint32_t fixed, Place* best) {
  EdgeScratch& sc = c.sc;
  const std::vector<glm::dvec3>& xs = c.m.x;
  *best = Place{};
  if (how == Mode::kFixed) {
    try_point(c, a, b, xs[fixed], best);
    return;
  }
  sc.use_form = c.opt.combine == PoseCombine::kSum;
  if (sc.use_form && !sc.form_ready) {
    build_form(c, a, b);
    sc.form_ready = true;
  }
  if (how == Mode::kSegment) {
    search_segment(c, a, b, best);
  } else {
    if (c.opt.placement == Placement::kJoint) search_joint(c, a, b, best);
    else solve_per_pose(c, a, b, best);
    probe(c, a, b, xs[a], best);
    probe(c, a, b, xs[b], best);
    probe(c, a, b, 0.5 * (xs[a] + xs[b]), best);
  }
  if (sc.use_form && !sc.pair_exact && std::isfinite(best->cost)) {
    // Pruning made the form approximate: measure the winner exactly.
    glm::dvec3 x = best->x;
    double tw = best->t_weight;
    *best = Place{};
    sc.use_form = false;
    try_point(c, a, b, x, best, tw);
  }
  sc.use_form = false;
}

}  // namespace

bool evaluate(const Costing& c, uint32_t a, uint32_t b, Place* best) {
  const CollapseMesh& m = c.m;
  uint32_t fixed_strict = 0, fixed_geom = 0;
  const Mode strict = mode(m, a, b, &fixed_strict, true);
  const Mode geom = mode(m, a, b, &fixed_geom, false);  // never more constrained than strict
  if (geom == Mode::kIllegal) return false;
  begin_pair(c, a, b);
  place(c, a, b, geom, fixed_geom, best);
  if (strict == geom && (strict != Mode::kFixed || fixed_strict == fixed_geom)) {
    best->t_attr = attr_t(m, a, b, best->x);
    return std::isfinite(best->cost);
  }
  // The seam-keeping placement, if there is one, against the seam-breaking one plus its penalty.
  if (std::isfinite(best->cost)) {
    best->cost += seam_penalty(c, a, b);
    best->breaks_seam = true;
  }
  if (strict != Mode::kIllegal) {
    Place keep;
    place(c, a, b, strict, fixed_strict, &keep);
    if (keep.cost <= best->cost) *best = keep;
  }
  best->t_attr = attr_t(m, a, b, best->x);
  return std::isfinite(best->cost);
}

}  // namespace pm::detail
