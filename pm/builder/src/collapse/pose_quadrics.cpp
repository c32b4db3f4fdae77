// PoseQuadrics: every vertex posed and its quadric in every training pose, the skinning
// matrices they come from, and each vertex's own error form in bind space (see simplifier.h).
#include <algorithm>

#include "../edge_form.h"
#include "../parallel.h"
#include "simplifier.h"

namespace pm::detail {

// Made per costed pair and pose (not stored), so the sum is kept in registers.
Affine skin_matrix(const CollapseMesh& m, const PoseQuadrics& pq, int p, const JointSet& j, const WeightSet& w) {
  double r[12] = {};
  const std::vector<Affine>& joints = (*pq.joints)[p];
  for (int k = 0; k < m.domain->influence_limit; ++k) {  // slots past the domain's limit are zero
    if (!(w[k] > 0.0f)) continue;
    const double* s = joints[j[k]].m;
    const double wk = w[k];
#pragma GCC unroll 12
    for (int i = 0; i < 12; ++i) r[i] += wk * s[i];
  }
  Affine out;
  std::copy(r, r + 12, out.m);
  return out;
}

Affine morphed(const PoseQuadrics& pq, Affine s, uint32_t a, uint32_t b, double t, int p) {
  if (pq.morph.empty()) return s;
  const int P = pq.P;
  const glm::dvec3 d = (1.0 - t) * pq.morph[a * P + p] + t * pq.morph[b * P + p];
  double* m = s.m;
  for (int r = 0; r < 3; ++r) m[4 * r + 3] += m[4 * r] * d.x + m[4 * r + 1] * d.y + m[4 * r + 2] * d.z;
  return s;
}

namespace {

// Per face and corner k, whether the edge from corner k to k + 1 is a border or a material
// boundary (seam_between with uv = false): the faces around corner k's vertex tell, so faces are
// independent and run on every thread.
std::vector<std::array<bool, 3>> constrained_edges(const CollapseMesh& m, int threads) {
  auto is_constrained = [&](uint32_t f, int k) {
    const uint32_t u = m.fv[f][k], v = m.fv[f][(k + 1) % 3];
    const uint64_t key = edge_key(u, v);
    // How many face edges are (u, v), as a count over every face's edges would have it (a
    // degenerate face can hold it twice), and whether another face's wedges differ across it.
    int count = 0;
    bool seam = false;
    const std::vector<uint32_t>& faces = m.vf[u];
    for (std::size_t i = 0; i < faces.size(); ++i) {
      const uint32_t g = faces[i];
      if (i > 0 && faces[i - 1] == g) continue;  // u at two corners of a degenerate face
      for (int c = 0; c < 3; ++c) count += edge_key(m.fv[g][c], m.fv[g][(c + 1) % 3]) == key;
      if (g == f || seam) continue;
      bool has_v = false;
      for (int c = 0; c < 3; ++c) has_v = has_v || m.fv[g][c] == v;
      if (!has_v) continue;
      for (int c = 0; c < 3; ++c) {
        if (m.fv[g][c] == u && seam_between(m, m.fw[g][c], m.fw[f][k], false)) seam = true;
        if (m.fv[g][c] == v && seam_between(m, m.fw[g][c], m.fw[f][(k + 1) % 3], false)) seam = true;
      }
    }
    return count != 2 || seam;
  };
  std::vector<std::array<bool, 3>> constrained(m.fv.size());
  parallel_for(m.fv.size(), threads, [&](std::size_t f, int) {
    for (int k = 0; k < 3; ++k) constrained[f][k] = is_constrained(uint32_t(f), k);
  });
  return constrained;
}

// Adds weight * (n.y + d)^2 about the centre c: with y = c + u the plane is n.u + r, r = n.c + d
// (zero for the planes of the vertex's own faces, which pass through it).
void add_plane(CentredQuadric& s, const glm::vec3& centre, const glm::dvec3& n, double d, double weight) {
  const double r = glm::dot(n, glm::dvec3(centre)) + d;
  s.a00 += float(weight * n.x * n.x); s.a01 += float(weight * n.x * n.y); s.a02 += float(weight * n.x * n.z);
  s.a11 += float(weight * n.y * n.y); s.a12 += float(weight * n.y * n.z); s.a22 += float(weight * n.z * n.z);
  s.g0 += float(weight * n.x * r); s.g1 += float(weight * n.y * r); s.g2 += float(weight * n.z * r);
  s.e += float(weight * r * r);
}

}  // namespace

constexpr double kBoundaryWeight = 2.0;   // planes that hold borders and material boundaries

PoseQuadrics make_pose_quadrics(const CollapseMesh& m, const PoseJoints& poses, const std::vector<glm::dvec3>& morph,
                                int threads) {
  PoseQuadrics pq;
  pq.joints = &poses;
  const int P = int(poses.size());
  pq.morph = morph;
  const std::size_t V = m.x.size();
  pq.allocate(V, P);  // sets pq.P
  parallel_for(V, threads, [&](std::size_t v, int) {
    glm::vec3* y = pq.y(uint32_t(v));
    for (int p = 0; p < P; ++p) y[p] = glm::vec3(apply(vertex_skin(m, pq, uint32_t(v), p), m.x[v]));
  });
  // Border and seam edges: each face adds a plane through the edge, perpendicular to itself.
  const std::vector<std::array<bool, 3>> constrained = constrained_edges(m, threads);
  // Faces in order, each adding its planes to its corners in a block of consecutive poses: a
  // vertex's quadrics in those poses are adjacent in memory (q(v)[p]), so the faces around
  // it hit the same cache lines, and each face's plane is made once per pose. One block per
  // thread; within a block every quadric gets its planes in face order whatever the count.
  const int blocks = std::clamp(threads, 1, P);
  parallel_for(std::size_t(blocks), threads, [&](std::size_t block, int) {
    const int p0 = int(block) * P / blocks, p1 = int(block + 1) * P / blocks;
    for (uint32_t f = 0; f < m.fv.size(); ++f) {
      const std::array<uint32_t, 3>& fv = m.fv[f];
      for (int p = p0; p < p1; ++p) {
        const glm::dvec3 ys[3] = {pq.y(fv[0])[p], pq.y(fv[1])[p], pq.y(fv[2])[p]};
        glm::dvec3 n = glm::cross(ys[1] - ys[0], ys[2] - ys[0]);
        const double len = glm::length(n);
        if (!(len > 0.0)) continue;
        n /= len;
        for (int k = 0; k < 3; ++k) {
          CentredQuadric& q = pq.q(fv[k])[p];
          add_plane(q, pq.y(fv[k])[p], n, -glm::dot(n, ys[0]), 0.5 * len);
          q.area += float(0.5 * len);
        }
        for (int k = 0; k < 3; ++k) {
          if (!constrained[f][k]) continue;
          const glm::dvec3 e = ys[(k + 1) % 3] - ys[k];
          glm::dvec3 mn = glm::cross(e, n);
          const double ml = glm::length(mn);
          if (!(ml > 0.0)) continue;
          mn /= ml;
          const double d = -glm::dot(mn, ys[k]), weight = kBoundaryWeight * glm::dot(e, e);
          for (uint32_t v : {fv[k], fv[(k + 1) % 3]}) add_plane(pq.q(v)[p], pq.y(v)[p], mn, d, weight);
        }
      }
    }
  });
  pq.own_form.resize(V);
  pq.own_form_ready.assign(V, 0);
  return pq;
}

// g = A c + b (half the gradient at c), e = Q(c).
CentredQuadric centred(const Quadric& q, const glm::vec3& centre) {
  const glm::dvec3 c = centre;
  CentredQuadric s;
  s.a00 = float(q.a00); s.a01 = float(q.a01); s.a02 = float(q.a02);
  s.a11 = float(q.a11); s.a12 = float(q.a12); s.a22 = float(q.a22);
  s.g0 = float(q.a00 * c.x + q.a01 * c.y + q.a02 * c.z + q.b0);
  s.g1 = float(q.a01 * c.x + q.a11 * c.y + q.a12 * c.z + q.b1);
  s.g2 = float(q.a02 * c.x + q.a12 * c.y + q.a22 * c.z + q.b2);
  s.e = float(q.eval(c));
  s.area = float(q.area);
  return s;
}

// sum_p T_v^T Q_v T_v: the vertex's own error in bind space, made when first asked for.
const std::array<double, 10>& own_form(const CollapseMesh& m, PoseQuadrics& pq, uint32_t v) {
  if (pq.own_form_ready[v]) return pq.own_form[v];
  OwnFormSum sum;
  for (int p = 0; p < pq.P; ++p) add_own_pose_form(world_quadric(pq, v, p), vertex_skin(m, pq, v, p).m, &sum);
  double k[10];
  own_form_entries(sum, k);
  std::copy(k, k + 10, pq.own_form[v].begin());
  pq.own_form_ready[v] = 1;
  return pq.own_form[v];
}

}  // namespace pm::detail
