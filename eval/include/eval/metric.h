// Surface distance between two triangle meshes: the paper's Eq. 3, RMS and Hausdorff.
#pragma once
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

}  // namespace pm::eval
