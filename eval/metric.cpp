#include "eval/metric.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace pm::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

glm::dvec3 to_d(const glm::vec3& v) { return glm::dvec3(v); }

bool finite(const glm::dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Uniform double in [0, 1) from two 32-bit draws (53 bits). Written out instead of
// std::uniform_real_distribution, whose algorithm differs between standard libraries.
double uniform01(std::mt19937& rng) {
  const uint64_t a = rng() >> 5;  // 27 bits
  const uint64_t b = rng() >> 6;  // 26 bits
  return double((a << 26) | b) * (1.0 / 9007199254740992.0);
}

// Triangle t of `mesh` if its indices are in range and its corners finite.
bool fetch(const TriangleMesh& mesh, std::size_t t, glm::dvec3& a, glm::dvec3& b, glm::dvec3& c) {
  const std::size_t n = mesh.positions.size();
  const uint32_t i0 = mesh.indices[3 * t], i1 = mesh.indices[3 * t + 1], i2 = mesh.indices[3 * t + 2];
  if (i0 >= n || i1 >= n || i2 >= n) return false;
  a = to_d(mesh.positions[i0]);
  b = to_d(mesh.positions[i1]);
  c = to_d(mesh.positions[i2]);
  return finite(a) && finite(b) && finite(c);
}

// Twice the area; 0 for a degenerate triangle.
double double_area(const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  return glm::length(glm::cross(b - a, c - a));
}

glm::dvec3 closest_on_segment(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b) {
  const glm::dvec3 ab = b - a;
  const double len2 = glm::dot(ab, ab);
  if (len2 <= 0.0) return a;
  const double t = std::clamp(glm::dot(p - a, ab) / len2, 0.0, 1.0);
  return a + t * ab;
}

double dist2(const glm::dvec3& a, const glm::dvec3& b) {
  const glm::dvec3 d = a - b;
  return glm::dot(d, d);
}

// Squared distance from p to an AABB (0 inside).
double box_distance2(const glm::dvec3& p, const glm::dvec3& lo, const glm::dvec3& hi) {
  const double dx = std::max({lo.x - p.x, 0.0, p.x - hi.x});
  const double dy = std::max({lo.y - p.y, 0.0, p.y - hi.y});
  const double dz = std::max({lo.z - p.z, 0.0, p.z - hi.z});
  return dx * dx + dy * dy + dz * dz;
}

}  // namespace

glm::dvec3 closest_point_on_triangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                                     const glm::dvec3& c) {
  const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0.0 && d2 <= 0.0) return a;  // vertex region A

  const glm::dvec3 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0.0 && d4 <= d3) return b;  // vertex region B

  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return a + (d1 / (d1 - d3)) * ab;  // edge AB

  const glm::dvec3 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0.0 && d5 <= d6) return c;  // vertex region C

  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return a + (d2 / (d2 - d6)) * ac;  // edge AC

  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);  // edge BC

  const double denom = va + vb + vc;
  if (!(denom > 0.0)) {
    // Collinear corners: the triangle is its edges.
    const glm::dvec3 q0 = closest_on_segment(p, a, b), q1 = closest_on_segment(p, b, c),
                     q2 = closest_on_segment(p, c, a);
    const double e0 = dist2(p, q0), e1 = dist2(p, q1), e2 = dist2(p, q2);
    return e0 <= e1 ? (e0 <= e2 ? q0 : q2) : (e1 <= e2 ? q1 : q2);
  }
  const double v = vb / denom, w = vc / denom;
  return a + ab * v + ac * w;  // face region
}

std::vector<glm::dvec3> sample_surface(const TriangleMesh& mesh, int samples, uint32_t seed) {
  std::vector<glm::dvec3> points;
  const std::size_t tri_count = mesh.indices.size() / 3;
  std::vector<uint32_t> tris;
  std::vector<double> cumulative;  // running sum of doubled areas, over non-degenerate triangles
  double total = 0.0;
  for (std::size_t t = 0; t < tri_count; ++t) {
    glm::dvec3 a, b, c;
    if (!fetch(mesh, t, a, b, c)) continue;
    const double area = double_area(a, b, c);
    if (!(area > 0.0) || !std::isfinite(area)) continue;
    total += area;
    tris.push_back(uint32_t(t));
    cumulative.push_back(total);
  }
  if (tris.empty() || samples <= 0) return points;

  std::mt19937 rng(seed);
  points.reserve(std::size_t(samples));
  for (int s = 0; s < samples; ++s) {
    const double pick = uniform01(rng) * total;
    std::size_t k = std::size_t(std::upper_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin());
    k = std::min(k, tris.size() - 1);
    glm::dvec3 a, b, c;
    fetch(mesh, tris[k], a, b, c);
    // sqrt mapping of the unit square onto the triangle keeps the density uniform.
    const double r = std::sqrt(uniform01(rng));
    const double u = uniform01(rng);
    points.push_back(a * (1.0 - r) + b * (r * (1.0 - u)) + c * (r * u));
  }
  return points;
}

double bbox_diagonal(const TriangleMesh& mesh) {
  glm::dvec3 lo(kInf), hi(-kInf);
  bool any = false;
  for (std::size_t t = 0; t < mesh.indices.size() / 3; ++t) {
    glm::dvec3 a, b, c;
    if (!fetch(mesh, t, a, b, c)) continue;
    lo = glm::min(lo, glm::min(a, glm::min(b, c)));
    hi = glm::max(hi, glm::max(a, glm::max(b, c)));
    any = true;
  }
  return any ? glm::length(hi - lo) : 0.0;
}

TriangleBvh::TriangleBvh(const TriangleMesh& mesh) {
  std::vector<Triangle> source;
  source.reserve(mesh.indices.size() / 3);
  for (std::size_t t = 0; t < mesh.indices.size() / 3; ++t) {
    Triangle tri;
    if (!fetch(mesh, t, tri.a, tri.b, tri.c)) continue;
    const double area = double_area(tri.a, tri.b, tri.c);
    if (!(area > 0.0) || !std::isfinite(area)) continue;
    source.push_back(tri);
  }
  if (source.empty()) return;
  std::vector<uint32_t> order(source.size());
  std::vector<glm::dvec3> centroids(source.size());
  for (uint32_t i = 0; i < source.size(); ++i) {
    order[i] = i;
    centroids[i] = (source[i].a + source[i].b + source[i].c) / 3.0;
  }
  triangles_.reserve(source.size());
  nodes_.reserve(2 * source.size());  // a binary tree over n leaves' triangles has < 2n nodes
  nodes_.emplace_back();
  build(0, order, centroids, 0, uint32_t(order.size()), source);
}

void TriangleBvh::build(uint32_t node, std::vector<uint32_t>& order, const std::vector<glm::dvec3>& centroids,
                        uint32_t begin, uint32_t end, const std::vector<Triangle>& source) {
  constexpr uint32_t kLeafSize = 4;
  glm::dvec3 lo(kInf), hi(-kInf), clo(kInf), chi(-kInf);
  for (uint32_t i = begin; i < end; ++i) {
    const Triangle& t = source[order[i]];
    lo = glm::min(lo, glm::min(t.a, glm::min(t.b, t.c)));
    hi = glm::max(hi, glm::max(t.a, glm::max(t.b, t.c)));
    clo = glm::min(clo, centroids[order[i]]);
    chi = glm::max(chi, centroids[order[i]]);
  }
  nodes_[node].lo = lo;
  nodes_[node].hi = hi;
  if (end - begin <= kLeafSize) {
    nodes_[node].first = uint32_t(triangles_.size());
    nodes_[node].count = end - begin;
    for (uint32_t i = begin; i < end; ++i) triangles_.push_back(source[order[i]]);
    return;
  }
  // Median split on the longest axis of the centroids' box: balanced whatever the distribution.
  const glm::dvec3 extent = chi - clo;
  const int axis = extent.x >= extent.y ? (extent.x >= extent.z ? 0 : 2) : (extent.y >= extent.z ? 1 : 2);
  const uint32_t mid = begin + (end - begin) / 2;
  std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                   [&](uint32_t x, uint32_t y) { return centroids[x][axis] < centroids[y][axis]; });
  const uint32_t left = uint32_t(nodes_.size());
  nodes_[node].first = left;
  nodes_[node].count = 0;
  nodes_.emplace_back();
  nodes_.emplace_back();
  build(left, order, centroids, begin, mid, source);
  build(left + 1, order, centroids, mid, end, source);
}

double TriangleBvh::distance_squared(const glm::dvec3& p) const {
  if (nodes_.empty()) return kInf;
  double best = kInf;
  struct Entry {
    uint32_t node;
    double d2;
  };
  Entry stack[128];  // depth of a median-split tree is ~log2(n); 128 is far beyond any mesh
  int top = 0;
  stack[top++] = {0, box_distance2(p, nodes_[0].lo, nodes_[0].hi)};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.d2 >= best) continue;
    const Node& n = nodes_[e.node];
    if (n.count > 0) {
      for (uint32_t i = n.first; i < n.first + n.count; ++i) {
        const Triangle& t = triangles_[i];
        best = std::min(best, dist2(p, closest_point_on_triangle(p, t.a, t.b, t.c)));
      }
      continue;
    }
    const uint32_t l = n.first, r = n.first + 1;
    const double dl = box_distance2(p, nodes_[l].lo, nodes_[l].hi);
    const double dr = box_distance2(p, nodes_[r].lo, nodes_[r].hi);
    // Push the farther child first so the nearer one is searched first and tightens `best`.
    if (dl <= dr) {
      if (dr < best) stack[top++] = {r, dr};
      if (dl < best) stack[top++] = {l, dl};
    } else {
      if (dl < best) stack[top++] = {l, dl};
      if (dr < best) stack[top++] = {r, dr};
    }
  }
  return best;
}

SurfaceError surface_error(const TriangleMesh& original, const TriangleMesh& simplified, int samples,
                           uint32_t seed) {
  SurfaceError out;
  out.diagonal = bbox_diagonal(original);
  // Each side has its own stream, so the original's samples stay the same whatever it is compared to.
  const std::vector<glm::dvec3> xn = sample_surface(original, samples, seed);
  const std::vector<glm::dvec3> xi = sample_surface(simplified, samples, seed ^ 0x9e3779b9u);
  if (xn.empty() || xi.empty()) {
    out.eq3 = out.rms = out.hausdorff = kInf;
    return out;
  }
  const TriangleBvh mn(original), mi(simplified);
  double sum = 0.0, max2 = 0.0;
  for (const glm::dvec3& v : xn) {
    const double d2 = mi.distance_squared(v);
    sum += d2;
    max2 = std::max(max2, d2);
  }
  for (const glm::dvec3& v : xi) {
    const double d2 = mn.distance_squared(v);
    sum += d2;
    max2 = std::max(max2, d2);
  }
  const double count = double(xi.size() + xn.size());
  const double b = out.diagonal;
  out.eq3 = sum / (count * b);  // as printed: squared distances over a length, not over B^2
  out.rms = std::sqrt(sum / count) / b;
  out.hausdorff = std::sqrt(max2) / b;
  return out;
}

}  // namespace pm::eval
