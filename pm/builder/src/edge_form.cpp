// The per-edge error forms and the small linear algebra of the collapse costs (see edge_form.h).
#include "edge_form.h"

#include <cmath>
#include <cstring>

namespace pm::detail {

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

namespace {

// Two doubles in one register (GCC/Clang vector extension): each lane does what the scalar code
// would, in the same order, so the sums are the same to the last bit.
typedef double Lanes2 __attribute__((vector_size(16)));

// out[j] = column i of X dotted with column j of G, for j = 0..3 (X, G 3x4 row-major).
inline void product_row(const double* X, int i, const double* G, double out[4]) {
  for (int h = 0; h < 4; h += 2) {
    Lanes2 g0, g1, g2;
    std::memcpy(&g0, G + h, sizeof g0);
    std::memcpy(&g1, G + 4 + h, sizeof g1);
    std::memcpy(&g2, G + 8 + h, sizeof g2);
    const Lanes2 r = X[i] * g0 + X[4 + i] * g1 + X[8 + i] * g2;
    std::memcpy(out + h, &r, sizeof r);
  }
}

}  // namespace

// Adds pose p's forms: aa += T_a^T Q T_a, bb += T_b^T Q T_b, ab += sym(T_a^T Q T_b).
void add_pose_forms(const Quadric& q, const double* A, const double* B, double aa[10], double ab[10], double bb[10]) {
  double ga[12], gb[12], ua[4], ub[4];  // G = M T (3x4, row r, column c at 4r + c), u = T^T m
  for (int c = 0; c < 4; ++c) {
    ga[c] = q.a00 * A[c] + q.a01 * A[4 + c] + q.a02 * A[8 + c];
    ga[4 + c] = q.a01 * A[c] + q.a11 * A[4 + c] + q.a12 * A[8 + c];
    ga[8 + c] = q.a02 * A[c] + q.a12 * A[4 + c] + q.a22 * A[8 + c];
    gb[c] = q.a00 * B[c] + q.a01 * B[4 + c] + q.a02 * B[8 + c];
    gb[4 + c] = q.a01 * B[c] + q.a11 * B[4 + c] + q.a12 * B[8 + c];
    gb[8 + c] = q.a02 * B[c] + q.a12 * B[4 + c] + q.a22 * B[8 + c];
    ua[c] = q.b0 * A[c] + q.b1 * A[4 + c] + q.b2 * A[8 + c];
    ub[c] = q.b0 * B[c] + q.b1 * B[4 + c] + q.b2 * B[8 + c];
  }
  // Full 4x4 products X^T G (column i of X dotted with column j of G), two j at a time; the
  // upper triangles are then added.
  double maa[4][4], mbb[4][4], mab[4][4];
  for (int i = 0; i < 4; ++i) {
    product_row(A, i, ga, maa[i]);
    product_row(B, i, gb, mbb[i]);
    product_row(A, i, gb, mab[i]);
  }
  int e = 0;
  for (int i = 0; i < 4; ++i)
    for (int j = i; j < 4; ++j, ++e) {
      aa[e] += maa[i][j];
      bb[e] += mbb[i][j];
      ab[e] += 0.5 * (mab[i][j] + mab[j][i]);
    }
  static const int kLinear[3] = {3, 6, 8};
  for (int i = 0; i < 3; ++i) {
    aa[kLinear[i]] += ua[i];
    bb[kLinear[i]] += ub[i];
    ab[kLinear[i]] += 0.5 * (ua[i] + ub[i]);
  }
  aa[9] += 2.0 * ua[3] + q.c;
  bb[9] += 2.0 * ub[3] + q.c;
  ab[9] += ua[3] + ub[3] + q.c;
}

// k += T^T Q T for one pose (aa of add_pose_forms with T_a = T_b, a third of the work).
void add_own_pose_form(const Quadric& q, const double* A, double k[10]) {
  double g[12], u[4];
  for (int c = 0; c < 4; ++c) {
    g[c] = q.a00 * A[c] + q.a01 * A[4 + c] + q.a02 * A[8 + c];
    g[4 + c] = q.a01 * A[c] + q.a11 * A[4 + c] + q.a12 * A[8 + c];
    g[8 + c] = q.a02 * A[c] + q.a12 * A[4 + c] + q.a22 * A[8 + c];
    u[c] = q.b0 * A[c] + q.b1 * A[4 + c] + q.b2 * A[8 + c];
  }
  int e = 0;
  for (int i = 0; i < 4; ++i)
    for (int j = i; j < 4; ++j, ++e) k[e] += A[i] * g[j] + A[4 + i] * g[4 + j] + A[8 + i] * g[8 + j];
  k[3] += u[0];
  k[6] += u[1];
  k[8] += u[2];
  k[9] += 2.0 * u[3] + q.c;
}

}  // namespace pm::detail
