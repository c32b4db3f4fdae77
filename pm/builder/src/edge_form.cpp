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

// G = M T and u = T^T m (T 3x4 row-major; M, m of q), two columns of T at a time: G's row r,
// columns 2h and 2h + 1, in g[r][h]; u's entries 2h and 2h + 1 in u[h].
inline void pull_back(const Quadric& q, const double* T, Lanes2 g[3][2], Lanes2 u[2]) {
#pragma GCC unroll 2
  for (int h = 0; h < 2; ++h) {
    Lanes2 t0, t1, t2;
    std::memcpy(&t0, T + 2 * h, sizeof t0);
    std::memcpy(&t1, T + 4 + 2 * h, sizeof t1);
    std::memcpy(&t2, T + 8 + 2 * h, sizeof t2);
    g[0][h] = q.a00 * t0 + q.a01 * t1 + q.a02 * t2;
    g[1][h] = q.a01 * t0 + q.a11 * t1 + q.a12 * t2;
    g[2][h] = q.a02 * t0 + q.a12 * t1 + q.a22 * t2;
    u[h] = q.b0 * t0 + q.b1 * t1 + q.b2 * t2;
  }
}

// Entries (i, 2h) and (i, 2h + 1) of X^T G: column i of X dotted with those columns of G.
inline Lanes2 row_pair(const double* X, int i, const Lanes2 g[3][2], int h) {
  return X[i] * g[0][h] + X[4 + i] * g[1][h] + X[8 + i] * g[2][h];
}

// Entries (2h, i) and (2h + 1, i) of X^T G: columns 2h and 2h + 1 of X dotted with column i of G.
inline Lanes2 column_pair(const double* X, int i, const Lanes2 g[3][2], int h) {
  Lanes2 x0, x1, x2;
  std::memcpy(&x0, X + 2 * h, sizeof x0);
  std::memcpy(&x1, X + 4 + 2 * h, sizeof x1);
  std::memcpy(&x2, X + 8 + 2 * h, sizeof x2);
  return x0 * g[0][i / 2][i % 2] + x1 * g[1][i / 2][i % 2] + x2 * g[2][i / 2][i % 2];
}

// Upper triangle of the entries (i, j) in lane pairs, into 00 01 02 03 11 12 13 22 23 33.
void entries(const Lanes2 rows[4][2], double k[10]) {
  int e = 0;
  for (int i = 0; i < 4; ++i)
    for (int j = i; j < 4; ++j, ++e) k[e] = rows[i][j / 2][j % 2];
}

}  // namespace

// The sums are kept as 4x4 matrices in lane pairs (s[i][h]: entries (i, 2h) and (i, 2h + 1)), of
// which only the upper triangles are made: rows 2 and 3 skip columns 0 and 1. Per entry and pose
// the terms are added in the order of the plain per-entry loop (x^T G, then the linear term).
void edge_forms(int P, const Quadric* q, const Affine* A, const Affine* B, double aa[10], double ab[10], double bb[10]) {
  Lanes2 saa[4][2] = {}, sbb[4][2] = {}, sab[4][2] = {};
  for (int p = 0; p < P; ++p) {
    const double* a = A[p].m;
    const double* b = B[p].m;
    Lanes2 ga[3][2], gb[3][2], ua[2], ub[2];
    pull_back(q[p], a, ga, ua);
    pull_back(q[p], b, gb, ub);
#pragma GCC unroll 4
    for (int i = 0; i < 4; ++i)
#pragma GCC unroll 2
      for (int h = i / 2; h < 2; ++h) {
        saa[i][h] += row_pair(a, i, ga, h);
        sbb[i][h] += row_pair(b, i, gb, h);
        sab[i][h] += 0.5 * (row_pair(a, i, gb, h) + column_pair(a, i, gb, h));
      }
    // The linear terms: column 3 of rows 0-2, and the constant at (3, 3).
#pragma GCC unroll 3
    for (int i = 0; i < 3; ++i) {
      const double uai = ua[i / 2][i % 2], ubi = ub[i / 2][i % 2];
      saa[i][1][1] += uai;
      sbb[i][1][1] += ubi;
      sab[i][1][1] += 0.5 * (uai + ubi);
    }
    saa[3][1][1] += 2.0 * ua[1][1] + q[p].c;
    sbb[3][1][1] += 2.0 * ub[1][1] + q[p].c;
    sab[3][1][1] += ua[1][1] + ub[1][1] + q[p].c;
  }
  entries(saa, aa);
  entries(sab, ab);
  entries(sbb, bb);
}

void add_own_pose_form(const Quadric& q, const double* T, OwnFormSum* sum) {
  Lanes2 g[3][2], u[2];
  pull_back(q, T, g, u);
#pragma GCC unroll 4
  for (int i = 0; i < 4; ++i)
#pragma GCC unroll 2
    for (int h = i / 2; h < 2; ++h) sum->rows[i][h] += row_pair(T, i, g, h);
  sum->rows[0][1][1] += u[0][0];
  sum->rows[1][1][1] += u[0][1];
  sum->rows[2][1][1] += u[1][0];
  sum->rows[3][1][1] += 2.0 * u[1][1] + q.c;
}

void own_form_entries(const OwnFormSum& sum, double k[10]) { entries(sum.rows, k); }

}  // namespace pm::detail
