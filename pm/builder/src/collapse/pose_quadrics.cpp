// PoseQuadrics: every vertex posed and its quadric in every training pose, the skinning
// matrices they come from, and each vertex's own error form in bind space (see simplifier.h).
#include <algorithm>
#include <cmath>
#include <utility>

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

namespace {

// s^2 for a joint matrix whose 3x3 part is s times a rotation (its columns orthogonal and of one
// length, to 1e-6 of it), exactly 1 for a rotation to 1e-6; 0 for any other.
double similarity_scale2(const Affine& joint) {
  const double* t = joint.m;
  double d[3][3];  // dot products of the columns
  for (int r = 0; r < 3; ++r)
    for (int c = r; c < 3; ++c) d[r][c] = t[r] * t[c] + t[4 + r] * t[4 + c] + t[8 + r] * t[8 + c];
  const double s2 = (d[0][0] + d[1][1] + d[2][2]) / 3.0;
  if (!(s2 > 0.0) || !std::isfinite(s2)) return 0.0;
  for (int r = 0; r < 3; ++r)
    for (int c = r; c < 3; ++c)
      if (!(std::abs(d[r][c] - (r == c ? s2 : 0.0)) < 1e-6 * s2)) return 0.0;
  const glm::dmat3 R(t[0], t[4], t[8], t[1], t[5], t[9], t[2], t[6], t[10]);
  if (!(glm::determinant(R) > 0.0)) return 0.0;
  return std::abs(s2 - 1.0) < 1e-6 ? 1.0 : s2;
}

// Per vertex, the joint that carries it and its whole neighbourhood rigidly (PoseQuadrics), or
// kNotRigid: one whose matrix is a similarity in every pose (scale2). Morph targets move vertices
// apart from their joints: none is rigid then.
std::vector<uint16_t> rigid_joints(const CollapseMesh& m, const PoseJoints& poses, const std::vector<double>& scale2,
                                   bool morphs, int threads) {
  const std::size_t V = m.x.size();
  std::vector<uint16_t> rigid(V, PoseQuadrics::kNotRigid);
  if (morphs) return rigid;
  const std::size_t J = poses[0].size();
  std::vector<uint8_t> joint_rigid(J, 1);
  for (std::size_t p = 0; p < poses.size(); ++p)
    for (std::size_t j = 0; j < J; ++j) joint_rigid[j] = joint_rigid[j] && scale2[p * J + j] > 0.0;
  parallel_for(V, threads, [&](std::size_t v, int) {
    int count = 0, k1 = 0;
    for (int k = 0; k < kMaxInfluences; ++k)
      if (m.weights[v][k] > 0.0f) ++count, k1 = k;
    const uint32_t j = m.joints[v][k1];
    if (count != 1 || m.weights[v][k1] != 1.0f || j >= PoseQuadrics::kNotRigid || !joint_rigid[j]) return;
    for (uint32_t f : m.vf[v])
      for (uint32_t n : m.fv[f])
        if (m.joints[n] != m.joints[v] || m.weights[n] != m.weights[v]) return;
    rigid[v] = uint16_t(j);
  });
  return rigid;
}

// A face's plane and, for each corner k with constrained[k], the plane through the edge from
// corner k to k + 1 perpendicular to the face, given the corners at ys, with the face's area:
// added to corner(k), a corner's quadric and the centre it is stored about (no quadric: skipped).
template <class Corner>
void add_face_planes(const glm::dvec3 ys[3], const std::array<bool, 3>& constrained, Corner corner) {
  glm::dvec3 n = glm::cross(ys[1] - ys[0], ys[2] - ys[0]);
  const double len = glm::length(n);
  if (!(len > 0.0)) return;
  n /= len;
  const std::pair<CentredQuadric*, glm::vec3> corners[3] = {corner(0), corner(1), corner(2)};
  auto add = [&](int k, const glm::dvec3& normal, double d, double weight) {
    if (corners[k].first) add_plane(*corners[k].first, corners[k].second, normal, d, weight);
  };
  for (int k = 0; k < 3; ++k) add(k, n, -glm::dot(n, ys[0]), 0.5 * len);
  for (int k = 0; k < 3; ++k) {
    if (!constrained[k]) continue;
    const glm::dvec3 e = ys[(k + 1) % 3] - ys[k];
    glm::dvec3 mn = glm::cross(e, n);
    const double ml = glm::length(mn);
    if (!(ml > 0.0)) continue;
    mn /= ml;
    const double d = -glm::dot(mn, ys[k]), weight = kBoundaryWeight * glm::dot(e, e);
    add(k, mn, d, weight);
    add((k + 1) % 3, mn, d, weight);
  }
  for (const auto& [q, centre] : corners)
    if (q) q->area += float(0.5 * len);
}

}  // namespace

PoseQuadrics make_pose_quadrics(const CollapseMesh& m, const PoseJoints& poses, const std::vector<glm::dvec3>& morph,
                                int threads) {
  PoseQuadrics pq;
  pq.joints = &poses;
  pq.bind = &m.x;
  const int P = int(poses.size());
  pq.morph = morph;
  const std::size_t V = m.x.size();
  for (const std::vector<Affine>& pose : poses)
    for (const Affine& joint : pose) pq.rigid_scale2.push_back(similarity_scale2(joint));
  pq.rigid_joint = rigid_joints(m, poses, pq.rigid_scale2, !morph.empty(), threads);
  std::vector<uint8_t> stored(V);
  bool any_rigid = false;
  for (std::size_t v = 0; v < V; ++v) {
    stored[v] = pq.rigid_joint[v] == PoseQuadrics::kNotRigid;
    any_rigid = any_rigid || !stored[v];
  }
  pq.allocate(stored, P);  // sets pq.P
  if (any_rigid) pq.rigid_q.resize(V);
  parallel_for(V, threads, [&](std::size_t v, int) {
    if (!stored[v]) return;
    glm::vec3* y = pq.y(uint32_t(v));
    for (int p = 0; p < P; ++p) y[p] = glm::vec3(apply(vertex_skin(m, pq, uint32_t(v), p), m.x[v]));
  });
  // Border and seam edges: each face adds a plane through the edge, perpendicular to itself.
  const std::vector<std::array<bool, 3>> constrained = constrained_edges(m, threads);
  // Faces in order, each adding its planes to its stored corners in a block of consecutive
  // poses: a vertex's quadrics in those poses are adjacent in memory (q(v)[p]), so the faces
  // around it hit the same cache lines, and each face's plane is made once per pose. One block
  // per thread; within a block every quadric gets its planes in face order whatever the count.
  // Rigid corners get theirs once, in bind space.
  const int blocks = std::clamp(threads, 1, P) + (any_rigid ? 1 : 0);
  parallel_for(std::size_t(blocks), threads, [&](std::size_t block, int) {
    if (any_rigid && block + 1 == std::size_t(blocks)) {
      for (uint32_t f = 0; f < m.fv.size(); ++f) {
        const std::array<uint32_t, 3>& fv = m.fv[f];
        if (stored[fv[0]] && stored[fv[1]] && stored[fv[2]]) continue;
        const glm::dvec3 xs[3] = {m.x[fv[0]], m.x[fv[1]], m.x[fv[2]]};
        add_face_planes(xs, constrained[f], [&](int k) {
          return stored[fv[k]] ? std::pair<CentredQuadric*, glm::vec3>() : std::pair(&pq.rigid_q[fv[k]], glm::vec3(xs[k]));
        });
      }
      return;
    }
    const int per_pose = blocks - (any_rigid ? 1 : 0);
    const int p0 = int(block) * P / per_pose, p1 = int(block + 1) * P / per_pose;
    for (uint32_t f = 0; f < m.fv.size(); ++f) {
      const std::array<uint32_t, 3>& fv = m.fv[f];
      if (!stored[fv[0]] && !stored[fv[1]] && !stored[fv[2]]) continue;
      for (int p = p0; p < p1; ++p) {
        // As float, as a stored corner's is.
        const glm::dvec3 ys[3] = {glm::vec3(posed(pq, fv[0], p)), glm::vec3(posed(pq, fv[1], p)),
                                  glm::vec3(posed(pq, fv[2], p))};
        add_face_planes(ys, constrained[f], [&](int k) {
          return stored[fv[k]] ? std::pair(&pq.q(fv[k])[p], pq.y(fv[k])[p]) : std::pair<CentredQuadric*, glm::vec3>();
        });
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
