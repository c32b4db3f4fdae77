// The builder: multi-pose quadric-error edge collapses, recorded as a progressive mesh per domain.
#pragma once
#include <cstddef>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "pm/error.h"
#include "pm/poses.h"
#include "pm/progressive_mesh.h"
#include "pm/scene.h"

namespace pm {

// Where the vertex that replaces a collapsed edge goes.
enum class Placement {
  kJoint,    // one optimum of the error summed over all poses (DESIGN.md, Math)
  kPerPose,  // the paper: solve Eq. 1 per pose, keep the best pose's point, map it to bind space
};
enum class PoseCombine { kSum, kMax };  // cost of a collapse across poses
// The new vertex's weights are always w' = (1 - t) w1 + t w2 (pruned, renormalised); the rule
// says where t comes from.
enum class WeightRule {
  kOptimal,      // t chosen with the position to minimise the multi-pose error (default; with
                 // PoseCombine::kMax or the paper's placement it falls back to kBarycentric)
  kBarycentric,  // Eq. 2 corrected: t = d1 / (d1 + d2), a vertex on v1 gets v1's weights
  kPrinted,      // the paper's Eq. 2 as printed: t = d2 / (d1 + d2), distances swapped
};

struct BuildOptions {
  PoseOptions poses;
  Placement placement = Placement::kJoint;
  PoseCombine combine = PoseCombine::kSum;
  WeightRule weights = WeightRule::kOptimal;
  // Stop after this many collapses per domain (tests compare the builder's own mesh at that
  // point with the stream's level); the stream then starts from that mesh.
  std::size_t max_collapses = std::numeric_limits<std::size_t>::max();
  // Refuse a build whose estimated peak memory (56 bytes per vertex and training pose plus 700
  // per vertex and face, build_memory_estimate()) is over this many bytes, before allocating it.
  std::size_t memory_budget = std::size_t(4) << 30;
  // Threads for the build (0 = every hardware thread). The output is the same for any count.
  int threads = 0;
  // Called now and then with (collapses done, collapses possible at most); may be empty.
  std::function<void(std::size_t, std::size_t)> progress;
};

struct DomainStats {
  std::size_t triangles_in = 0;     // after dropping degenerate faces
  std::size_t triangles_base = 0;   // coarsest level
  std::size_t degenerate_dropped = 0;
  std::size_t locked_vertices = 0;
  std::size_t non_manifold_faces = 0;  // faces kept but never collapsed
  double world_scale = 1.0;         // mesh units -> world units, applied to the domain's errors
};

struct BuildResult {
  std::vector<ProgressiveMesh> domains;   // primitives sharing a skin, or one static mesh
  std::vector<PoseSpec> poses;            // training poses of the skinned domains
  std::vector<DomainStats> stats;         // per domain
  // What the build left out, one line per kind (e.g. a mesh without area, passed through as it is).
  std::vector<std::string> warnings;
  double milliseconds = 0.0;
};

// The builder's peak memory for `vertices` welded vertices, `faces` faces, `poses` training poses
// and `joints` joints, bytes (an estimate from the counts, made before anything is allocated).
std::size_t build_memory_estimate(std::size_t vertices, std::size_t faces, std::size_t poses, std::size_t joints);

// Builds the whole progressive mesh of every domain of `scene`. Errors: over the memory budget,
// a training pose whose skinning matrices are not finite (naming the pose and joint node), ...
Expected<BuildResult> build_progressive_meshes(const Scene& scene, const BuildOptions& options);

}  // namespace pm
