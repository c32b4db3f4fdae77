// Surface distance between two triangle meshes: the paper's Eq. 3, RMS and Hausdorff.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

namespace pm::eval {

struct TriangleMesh {
  std::vector<glm::vec3> positions;
  std::vector<uint32_t> indices;  // 3 per triangle
};

struct SurfaceError {
  double eq3 = 0.0;        // Eq. 3 exactly as printed: (sum d^2 both ways) / ((|Xi| + |Xn|) * B)
  double rms = 0.0;        // sqrt(sum d^2 both ways / (|Xi| + |Xn|)) / B
  double hausdorff = 0.0;  // max d both ways / B
  double diagonal = 0.0;   // B: bounding-box diagonal of `original`
};

// Samples `samples` points area-uniformly on each mesh (fixed seed), takes exact
// point-to-triangle distances to the other mesh through a BVH, and combines them both ways.
// Degenerate triangles are ignored; an empty mesh gives infinite errors.
SurfaceError surface_error(const TriangleMesh& original, const TriangleMesh& simplified,
                           int samples = 20000, uint32_t seed = 1);

// Building blocks of surface_error, public for tests and for callers that query one mesh often.

// Closest point to p on triangle abc (Ericson, Real-Time Collision Detection, 5.1.5); a degenerate
// triangle is treated as its edges.
glm::dvec3 closest_point_on_triangle(const glm::dvec3& p, const glm::dvec3& a, const glm::dvec3& b,
                                     const glm::dvec3& c);

// `samples` points area-uniformly distributed over the non-degenerate triangles of `mesh` (empty if
// there are none). std::mt19937 with its own uniform mapping, so the points are the same everywhere.
std::vector<glm::dvec3> sample_surface(const TriangleMesh& mesh, int samples, uint32_t seed);

// Bounding-box diagonal of the vertices that triangles of `mesh` reference.
double bbox_diagonal(const TriangleMesh& mesh);

// Nearest-triangle queries over the non-degenerate triangles of one mesh (median-split AABB tree).
class TriangleBvh {
 public:
  explicit TriangleBvh(const TriangleMesh& mesh);
  bool empty() const { return triangles_.empty(); }
  std::size_t triangle_count() const { return triangles_.size(); }
  // Squared distance from p to the nearest triangle; infinity when empty.
  double distance_squared(const glm::dvec3& p) const;

 private:
  struct Triangle {
    glm::dvec3 a, b, c;
  };
  struct Node {
    glm::dvec3 lo, hi;
    uint32_t first = 0;  // leaf: first triangle; inner: left child (right child is first + 1)
    uint32_t count = 0;  // triangles in a leaf, 0 for an inner node
  };
  void build(uint32_t node, std::vector<uint32_t>& order, const std::vector<glm::dvec3>& centroids,
             uint32_t begin, uint32_t end, const std::vector<Triangle>& source);
  std::vector<Triangle> triangles_;  // in leaf order
  std::vector<Node> nodes_;          // nodes_[0] is the root
};

}  // namespace pm::eval
