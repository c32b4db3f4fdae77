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
  yc.resize(P);
  for (int p = 0; p < P; ++p) yc[p] = apply(morphed(pq, skin_matrix(m, pq, p, j, w), a, b, place.t_attr, p), place.x);
  for (uint32_t v : {a, b})
    for (uint32_t f : m.vf[v]) {
      // Every face with both a and b is on the edge (s.faces).
      if (std::find(s.faces.begin(), s.faces.end(), f) != s.faces.end()) continue;
      // One corner moves (a face with both a and b is on the edge); its poses come from yc.
      const int moving = m.fv[f][0] == v ? 0 : m.fv[f][1] == v ? 1 : 2;
      const glm::vec3* corner[3] = {&pq.y[m.fv[f][0] * P], &pq.y[m.fv[f][1] * P], &pq.y[m.fv[f][2] * P]};
      for (int p = 0; p < P; ++p) {
        const glm::dvec3 before[3] = {corner[0][p], corner[1][p], corner[2][p]};
        glm::dvec3 after[3] = {before[0], before[1], before[2]};
        after[moving] = yc[p];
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
