// Plane quadrics (Garland-Heckbert), in double: posed coordinates of real rigs reach metres while
// collapses move micrometres (the simplifier stores them in float about each vertex instead:
// CentredQuadric in collapse/simplifier.h).
#include "build_internal.h"

namespace pm::detail {

void Quadric::add(const Quadric& q) {
  a00 += q.a00; a01 += q.a01; a02 += q.a02; a11 += q.a11; a12 += q.a12; a22 += q.a22;
  b0 += q.b0; b1 += q.b1; b2 += q.b2; c += q.c; area += q.area;
}

void Quadric::add_plane(const glm::dvec3& n, double d, double weight) {
  a00 += weight * n.x * n.x; a01 += weight * n.x * n.y; a02 += weight * n.x * n.z;
  a11 += weight * n.y * n.y; a12 += weight * n.y * n.z; a22 += weight * n.z * n.z;
  b0 += weight * n.x * d; b1 += weight * n.y * d; b2 += weight * n.z * d;
  c += weight * d * d;
}

double Quadric::eval(const glm::dvec3& y) const {
  double x = y.x, v = y.y, z = y.z;
  return a00 * x * x + 2 * a01 * x * v + 2 * a02 * x * z + a11 * v * v + 2 * a12 * v * z + a22 * z * z +
         2 * (b0 * x + b1 * v + b2 * z) + c;
}

}  // namespace pm::detail
