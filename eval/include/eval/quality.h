// The quality harness: evaluation poses the builder did not train on, the error of a simplified
// skinned mesh over them, and every method of the comparison (skelpm settings and the baselines a
// user would pick instead) run on one model at chosen triangle fractions.
#pragma once
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "eval/metric.h"
#include "eval/posing.h"
#include "pm/build.h"
#include "pm/scene.h"

namespace pm::eval {

// One evaluation pose: a skinning matrix per joint of the skin, and where it came from.
struct EvalPose {
  std::string label;  // e.g. "Run@0.525" or "random#3" or "bind"
  int clip = -1;      // animation frames: the clip; else -1
  float time = 0.0f;  // animation frames: seconds
  std::vector<glm::mat4> joints;
  // World matrix of every node of the scene the pose was made for (empty for the bind pose), so
  // another skin on the same skeleton (matched by node name, as pmeval does) can be posed alike.
  std::vector<glm::mat4> globals;
  MorphWeights morph;  // morph target weights per glTF mesh (defaults, or the frame's)
};

// The clips of `scene` that move `skin` (a channel targets one of its joints or their ancestors,
// or animates the morph weights of a node instancing one of its meshes) and last longer than an
// instant.
std::vector<int> animated_clips(const Scene& scene, int skin);

// `per_clip` frames of each animated clip at start + (i + offset) * (end - start) / per_clip.
// The builder's training frames sit at the midpoints (i + 0.5) / K of K equal intervals; with the
// default offset 0.25 a frame coincides with one only if K (4i + 1) = 2 n (2j + 1), i.e. when K is
// even and has exactly one factor 2 more than n: never for n = 10 and the default K = 8 (nor odd
// K, K = 2, 16), but sometimes for K = 4 or 12. `exclude` drops the frames within 1e-5 of the clip's length of a
// listed (clip, time) too, e.g. a container's or a build's recorded training poses, so the result
// is held out whatever K was.
struct ClipTime {
  int clip = -1;
  float time = 0.0f;
};
// The animation frames among `poses` (e.g. BuildResult::poses or Container::training_poses).
std::vector<ClipTime> training_frames(const std::vector<PoseSpec>& poses);
std::vector<EvalPose> held_out_frames(const Scene& scene, int skin, int per_clip = 10, double offset = 0.25,
                                      const std::vector<ClipTime>& exclude = {});

// `count` random poses: every joint of `skin` rotated, on top of its rest local rotation, by an
// angle uniform in [0, max_degrees] about an axis uniform on the sphere (children follow).
// Fixed seed, own uniform mapping over std::mt19937: the same poses on every platform.
std::vector<EvalPose> random_poses(const Scene& scene, int skin, int count, float max_degrees = 30.0f,
                                   uint32_t seed = 7);

// The bind pose: identity skinning matrices.
EvalPose bind_pose(const Scene& scene, int skin);

// Error of `simplified` against `original` (both SkinnedMesh in the same bind space, same joint
// list), both posed with eval::pose in every pose, surface_error per pose (B: the posed
// original's bounding-box diagonal in that pose). Poses are spread over `threads` threads
// (0 = std::thread::hardware_concurrency()).
struct ErrorSummary {
  std::vector<SurfaceError> per_pose;
  double mean_eq3 = 0.0, max_eq3 = 0.0;
  double mean_rms = 0.0, max_rms = 0.0;
  double mean_hausdorff = 0.0, max_hausdorff = 0.0;
};
ErrorSummary pose_error(const SkinnedMesh& original, const SkinnedMesh& simplified, const std::vector<EvalPose>& poses,
                        int samples = 10000, int threads = 0);
// The same with `simplified` posed by its own skinning matrices, simplified_joints[i] in poses[i]
// (a foreign skin matched by name, see matched_joint_matrices); empty: poses[i].joints for both.
ErrorSummary pose_error(const SkinnedMesh& original, const SkinnedMesh& simplified, const std::vector<EvalPose>& poses,
                        const std::vector<std::vector<glm::mat4>>& simplified_joints, int samples = 10000,
                        int threads = 0);
// Mean and max of per-pose errors.
ErrorSummary summarize(std::vector<SurfaceError> per_pose);

// The methods of the comparison.
enum class Method {
  kSkelpm,           // default BuildOptions
  kSkelpmBindOnly,   // training on the bind pose alone (Houle and Poulin's single-pose setting)
  kSkelpmBarycentric,  // Eq. 2 corrected: t from the distances (WeightRule::kBarycentric)
  kSkelpmPrinted,    // Eq. 2 exactly as printed (WeightRule::kPrinted)
  kSkelpmPaper,      // the paper's per-pose placement (Placement::kPerPose)
  kMeshopt,          // meshopt_simplify on the bind pose, welded by position first
  kMeshoptIndexed,   // meshopt_simplify on the index buffer as stored (attribute seams kept; cannot
                     // simplify a mesh whose triangles share no vertices, such as Fox.glb)
  kOpenMesh,         // OpenMesh Decimater + ModQuadric on the bind pose
};
const std::vector<Method>& all_methods();  // every method above, in this order
const char* method_name(Method method);  // short, e.g. "skelpm", "bind-only", "meshopt"
bool is_skelpm(Method method);
// BuildOptions of a skelpm method (default options otherwise).
BuildOptions method_options(Method method);

// The skin whose primitives the comparison simplifies: the skinned domain with the most
// triangles (the real models have one); -1 if the scene has no skinned primitive.
int main_skin(const Scene& scene);

// The mesh a method makes from the skinned domain `skin` of `scene` at each fraction of its
// triangles. skelpm methods build the whole progressive mesh once and take, per fraction, the
// smallest level with at least fraction * finest triangles; the baselines are run per fraction
// with a target of round(fraction * triangles) (they stop at or below it, or where they cannot
// go on). Throws pm::Failure when the builder fails.
struct MethodMeshes {
  Method method = Method::kSkelpm;
  std::vector<SkinnedMesh> meshes;  // one per fraction
  double build_ms = 0.0;            // skelpm: the whole progressive mesh; baselines: all fractions
  std::vector<double> ms;           // per fraction: skelpm: build_ms (one build serves every level,
                                    // plus the level's extraction); baselines: that fraction's run
};
MethodMeshes simplify_with(const Scene& scene, int skin, Method method, const std::vector<double>& fractions);

// Triangles of a SkinnedMesh.
inline std::size_t triangle_count(const SkinnedMesh& mesh) { return mesh.indices.size() / 3; }

// `mesh` with its wedges welded by exact position (the first wedge at a position keeps its joints
// and weights), degenerate triangles after welding dropped. What a user of a position-based
// simplifier does with a mesh whose triangles do not share vertices (Fox.glb), and harmless
// otherwise: the metric looks at positions only.
SkinnedMesh weld_by_position(const SkinnedMesh& mesh);

// Posing another file's skinned mesh (a simplifier's output) with ORIGINAL's skeleton and clips,
// so a tool that rewrote the animation cannot hide error. RESULT's skin joints are matched to
// ORIGINAL's nodes by name (of several equally named nodes, the one that is a joint of ORIGINAL's
// skin); a joint without a name, or whose name ORIGINAL lacks, throws pm::Failure naming it.
std::vector<int> match_joints_by_name(const Scene& original, int original_skin, const Scene& result, int result_skin,
                                      const std::string& original_name = "ORIGINAL",
                                      const std::string& result_name = "RESULT");
// RESULT's skinning matrices from ORIGINAL's node world matrices (EvalPose::globals), with
// RESULT's own inverse bind matrices: J_j = G_original(matched_j) * IBM_result_j.
std::vector<glm::mat4> matched_joint_matrices(const Skin& result_skin, const std::vector<int>& matched,
                                              const std::vector<glm::mat4>& original_globals);
// RESULT's skinning matrices in ORIGINAL's bind pose (where ORIGINAL's inverse bind matrices put
// its joints): inverse(IBM_original) * IBM_result, exactly identity where the two are equal; a
// matched node that is no joint of ORIGINAL's skin stays at its rest transform.
std::vector<glm::mat4> matched_bind_matrices(const Scene& original, int original_skin, const Skin& result_skin,
                                             const std::vector<int>& matched);

// Smallest level of `pm` with at least `fraction` of its finest triangle count.
std::size_t level_for_fraction(const ProgressiveMesh& pm, double fraction);

}  // namespace pm::eval
