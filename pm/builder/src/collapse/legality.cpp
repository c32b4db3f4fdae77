// Legality of a collapse: the link condition, no duplicate face, no primitive losing its last
// faces, and no surviving face that flips or turns into a needle in any training pose (see
// simplifier.h).
#include <algorithm>
#include <cmath>

#include "../edge_form.h"
#include "simplifier.h"

namespace pm::detail {

constexpr double kMinNormalCos = 0.05;    // a face may turn by up to ~87 degrees in one collapse
constexpr double kMinQuality = 0.02;      // 4 sqrt(3) area / sum of squared edges (1 = equilateral)

namespace {

// The face test below runs on one pose (T = double) or two poses at once, one in each lane of a
// vector register (T = Lanes2, edge_form.h): each lane does the scalar operations in glm's order,
// so both give the same answer.

template <class T>
struct V3 {
  T x, y, z;
};
template <class T>
V3<T> operator-(const V3<T>& a, const V3<T>& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class T>
V3<T> cross(const V3<T>& x, const V3<T>& y) {
  return {x.y * y.z - y.y * x.z, x.z * y.x - y.z * x.x, x.x * y.y - y.x * x.y};
}
template <class T>
T dot(const V3<T>& a, const V3<T>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
typedef decltype(Lanes2{} > Lanes2{}) Mask2;  // a lane comparison's result: all bits set where true
inline bool all_of(int b) { return b; }
inline bool any_of(int b) { return b; }
inline bool all_of(const Mask2& m) { return m[0] && m[1]; }
inline bool any_of(const Mask2& m) { return m[0] || m[1]; }
inline double zero_unless(bool keep, double v) { return keep ? v : 0.0; }
inline Lanes2 zero_unless(const Mask2& keep, const Lanes2& v) { return Lanes2(Mask2(v) & keep); }

// Squared shape quality of a triangle, (4 sqrt(3) area / sum of squared edges)^2 (1 for
// equilateral, 0 for degenerate); `normal` gets the unnormalised cross product (p1-p0) x (p2-p0).
template <class T>
T quality2(const V3<T>& p0, const V3<T>& p1, const V3<T>& p2, V3<T>* normal) {
  const V3<T> n = cross(p1 - p0, p2 - p0);
  *normal = n;
  const T edges = dot(p1 - p0, p1 - p0) + dot(p2 - p1, p2 - p1) + dot(p0 - p2, p0 - p2);
  return zero_unless(edges > 0.0, 12.0 * dot(n, n) / (edges * edges));
}

// Whether a face keeps its side and its shape (in every lane) when its corner `moving` goes to y.
template <class T>
bool face_sound(const V3<T> before[3], int moving, const V3<T>& y) {
  V3<T> after[3] = {before[0], before[1], before[2]};
  after[moving] = y;
  const V3<T> n0 = cross(before[1] - before[0], before[2] - before[0]);
  V3<T> n1;
  const T q1 = quality2(after[0], after[1], after[2], &n1);
  const T d = dot(n0, n1);
  if (!all_of((d > 0.0) & (d * d > kMinNormalCos * kMinNormalCos * dot(n0, n0) * dot(n1, n1)))) return false;
  // A needle is refused unless the face was already one and gets no worse.
  const auto needle = q1 < kMinQuality * kMinQuality;
  if (!any_of(needle)) return true;
  V3<T> n;
  return !any_of(needle & (q1 < quality2(before[0], before[1], before[2], &n)));
}

V3<double> at(const glm::vec3* y, int p) { return {y[p].x, y[p].y, y[p].z}; }
V3<double> at(const glm::dvec3* y, int p) { return {y[p].x, y[p].y, y[p].z}; }
template <class Y>
V3<Lanes2> pair_at(const Y* y, int p) {
  return {Lanes2{double(y[p].x), double(y[p + 1].x)}, Lanes2{double(y[p].y), double(y[p + 1].y)},
          Lanes2{double(y[p].z), double(y[p + 1].z)}};
}

// Where in s.rigid_posed a rigid vertex's posed positions are (made on first use in this
// legal() call, as float like a stored vertex's, in the first `poses` poses); 0 for a stored vertex.
std::size_t rigid_poses(const PoseQuadrics& pq, CollapseScratch& s, uint32_t v, int poses) {
  if (pq.stored(v)) return 0;
  const std::size_t P = std::size_t(pq.P);
  for (std::size_t i = 0; i < s.rigid_vertices.size(); ++i)
    if (s.rigid_vertices[i] == v) return i * P;
  const std::size_t at = s.rigid_posed.size();
  s.rigid_vertices.push_back(v);
  s.rigid_posed.resize(at + P);
  for (int p = 0; p < poses; ++p) s.rigid_posed[at + p] = glm::vec3(posed(pq, v, p));
  return at;
}

// Whether every face around a and b, and the new vertex (weights j, w), move with one rigid
// vertex's joint: one similarity with a positive determinant, which keeps every face's side and
// shape, so one pose decides for all.
bool one_motion(const CollapseMesh& m, const PoseQuadrics& pq, uint32_t a, uint32_t b, const JointSet& j,
                const WeightSet& w) {
  if (pq.stored(a) || pq.stored(b) || pq.rigid_joint[a] != pq.rigid_joint[b]) return false;
  if (!only_joint(j, w, pq.rigid_joint[a])) return false;
  for (uint32_t v : {a, b})
    for (uint32_t f : m.vf[v])
      for (uint32_t c : m.fv[f])
        if (pq.stored(c) || pq.rigid_joint[c] != pq.rigid_joint[a]) return false;
  return true;
}

}  // namespace

bool legal(const CollapseMesh& m, const PoseQuadrics& pq, CollapseScratch& s, uint32_t a, uint32_t b,
           const Place& place, const JointSet& j, const WeightSet& w) {
  const int P = pq.P;
  // Link condition: the common neighbours of a and b are exactly the apexes of the faces on ab.
  edge_faces(m, a, b, &s.faces);
  if (s.faces.empty() || s.faces.size() > 2) return false;
  // Every primitive keeps a face: the one or two faces on ab may not be all that is left of theirs.
  for (uint32_t f : s.faces) {
    const uint16_t p = m.wedges[m.fw[f][0]].primitive;
    uint32_t dying = 0;
    for (uint32_t g : s.faces) dying += m.wedges[m.fw[g][0]].primitive == p;
    if (dying >= m.primitive_faces[p]) return false;
  }
  std::vector<uint32_t>& na = s.na;
  std::vector<uint32_t>& nb = s.nb;
  neighbours(m, a, &na);
  neighbours(m, b, &nb);
  std::size_t common = 0;
  for (std::size_t i = 0, k = 0; i < na.size() && k < nb.size();) {
    if (na[i] < nb[k]) ++i;
    else if (na[i] > nb[k]) ++k;
    else { ++common; ++i; ++k; }
  }
  if (common != s.faces.size()) return false;
  // No two faces of the result may share all three vertices (a tetrahedron would fold flat).
  for (uint32_t f : m.vf[a]) {
    if (std::find(s.faces.begin(), s.faces.end(), f) != s.faces.end()) continue;
    std::array<uint32_t, 3> fa = m.fv[f];
    for (uint32_t& v : fa) v = v == a ? b : v;
    std::sort(fa.begin(), fa.end());
    for (uint32_t g : m.vf[b]) {
      std::array<uint32_t, 3> gb = m.fv[g];
      std::sort(gb.begin(), gb.end());
      if (fa == gb) return false;
    }
  }

  // Geometry in every pose: no surviving face flips or turns into a needle.
  std::vector<glm::dvec3>& yc = s.yc;
  s.rigid_vertices.clear();
  s.rigid_posed.clear();
  yc.resize(P);
  for (int p = 0; p < P; ++p) yc[p] = apply(morphed(pq, skin_matrix(m, pq, p, j, w), a, b, place.t_attr, p), place.x);
  const int checked = one_motion(m, pq, a, b, j, w) ? 1 : P;
  for (uint32_t v : {a, b})
    for (uint32_t f : m.vf[v]) {
      // Every face with both a and b is on the edge (s.faces).
      if (std::find(s.faces.begin(), s.faces.end(), f) != s.faces.end()) continue;
      // One corner moves (a face with both a and b is on the edge); its poses come from yc.
      const int moving = m.fv[f][0] == v ? 0 : m.fv[f][1] == v ? 1 : 2;
      std::size_t at_rigid[3];
      for (int k = 0; k < 3; ++k) at_rigid[k] = rigid_poses(pq, s, m.fv[f][k], checked);
      const glm::vec3* corner[3];
      for (int k = 0; k < 3; ++k)
        corner[k] = pq.stored(m.fv[f][k]) ? pq.y(m.fv[f][k]) : s.rigid_posed.data() + at_rigid[k];
      int p = 0;
      for (; p + 1 < checked; p += 2) {  // two poses at a time
        const V3<Lanes2> before[3] = {pair_at(corner[0], p), pair_at(corner[1], p), pair_at(corner[2], p)};
        if (!face_sound(before, moving, pair_at(yc.data(), p))) return false;
      }
      if (p < checked) {
        const V3<double> before[3] = {at(corner[0], p), at(corner[1], p), at(corner[2], p)};
        if (!face_sound(before, moving, at(yc.data(), p))) return false;
      }
    }
  return true;
}

// When the best placement of a free or sliding collapse is refused (a face would flip or turn
// into a needle in some pose), the cheapest legal one among the endpoints, the midpoint and points
// along the edge, costed exactly.
bool legal_alternative(const Costing& c, CollapseScratch& s, uint32_t a, uint32_t b, const Place& refused, Place* out) {
  const CollapseMesh& m = c.m;
  uint32_t fixed = 0;
  const Mode how = mode(m, a, b, &fixed, !refused.breaks_seam);
  if (how != Mode::kFree && how != Mode::kSegment) return false;
  begin_pair(c, a, b);
  const double penalty = refused.breaks_seam ? seam_penalty(c, a, b) : 0.0;
  std::vector<Place> options;
  for (int i = 0; i <= 8; ++i) {
    Place p;
    try_point(c, a, b, glm::mix(m.x[a], m.x[b], i / 8.0), &p);
    if (!std::isfinite(p.cost) || p.x == refused.x) continue;
    p.t_attr = attr_t(m, a, b, p.x);
    p.cost += penalty;
    p.breaks_seam = refused.breaks_seam;
    options.push_back(p);
  }
  std::sort(options.begin(), options.end(), [](const Place& x, const Place& y) { return x.cost < y.cost; });
  for (const Place& p : options) {
    JointSet j;
    WeightSet w;
    bool exact;
    blend_weights(m, a, b, p.t_weight, &j, &w, &exact);
    if (legal(m, c.pq, s, a, b, p, j, w)) {
      *out = p;
      return true;
    }
  }
  return false;
}

}  // namespace pm::detail
