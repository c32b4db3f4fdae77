// Per-edge error forms: the multi-pose quadric error of collapsing an edge, pulled back to bind
// space as 4x4 forms in [x;1], plus the few small solvers the candidate search uses. Plain data in
// and out; nothing here knows the mesh.
#pragma once
#include <glm/glm.hpp>

#include "build_internal.h"

namespace pm::detail {

// x rounded to float, as the stream stores positions: candidates are costed where they will be.
// Each coordinate passes through a volatile float because GCC 12.2 at -O2 drops the round trip
// where it vectorises it (SLP, two coordinates at once: seen in probe(), collapse/edge_cost.cpp,
// x and y kept unrounded, z rounded); which calls it hit changed with unrelated edits, and so did
// results.
inline glm::dvec3 to_stored(const glm::dvec3& x) {
  volatile float f[3] = {float(x.x), float(x.y), float(x.z)};
  return {double(f[0]), double(f[1]), double(f[2])};
}

// y = S [x; 1]
inline glm::dvec3 apply(const Affine& s, const glm::dvec3& x) {
  const double* m = s.m;
  return {m[0] * x.x + m[1] * x.y + m[2] * x.z + m[3], m[4] * x.x + m[5] * x.y + m[6] * x.z + m[7],
          m[8] * x.x + m[9] * x.y + m[10] * x.z + m[11]};
}

// (1 - t) a + t b, entry by entry.
inline Affine blend(const Affine& a, const Affine& b, double t) {
  Affine r;
  for (int i = 0; i < 12; ++i) r.m[i] = (1.0 - t) * a.m[i] + t * b.m[i];
  return r;
}

// K0 + t K1 + t^2 K2: an edge's form at weight t (see edge_forms).
inline void form_at(const double k0[10], const double k1[10], const double k2[10], double t, double k[10]) {
  for (int i = 0; i < 10; ++i) k[i] = k0[i] + t * (k1[i] + t * k2[i]);
}

// Solves H x = -g, H symmetric given as 00 01 02 11 12 22; false when H is too ill-conditioned
// for the answer to mean anything.
bool solve3(const double h[6], const glm::dvec3& g, glm::dvec3* x);

// An edge's forms over all P poses. A[p] and B[p] are the endpoints' 3x4 skinning matrices in
// pose p (row r, column c at 4r + c), q[p] the pair's summed quadric there. Sets
// aa = sum_p T_a^T Q T_a, bb = sum_p T_b^T Q T_b, ab = sum_p sym(T_a^T Q T_b), each a symmetric
// 4x4 form in [x;1] stored as 00 01 02 03 11 12 13 22 23 33, so that the error at bind position
// x and weights (1-t) w_a + t w_b is (1-t)^2 aa + 2t(1-t) ab + t^2 bb evaluated at [x;1].
void edge_forms(int P, const Quadric* q, const Affine* A, const Affine* B, double aa[10], double ab[10], double bb[10]);

// Two doubles in one register (GCC/Clang vector extension): each lane does what the scalar code
// would, in the same order, so the sums are the same to the last bit.
typedef double Lanes2 __attribute__((vector_size(16)));

// A vertex's own form sum_p T_p^T Q_p T_p (the aa of edge_forms with T_a = T_b), summed one pose
// at a time: rows[i][h] holds entries (i, 2h) and (i, 2h + 1) of the upper triangle.
struct OwnFormSum {
  Lanes2 rows[4][2] = {};
};
void add_own_pose_form(const Quadric& q, const double* T, OwnFormSum* sum);
void own_form_entries(const OwnFormSum& sum, double k[10]);  // 00 01 02 03 11 12 13 22 23 33

}  // namespace pm::detail
