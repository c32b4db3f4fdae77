// Internal types shared by the builder's stages (domain -> quadrics -> collapses -> stream).
#pragma once
#include <array>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "pm/build.h"
#include "pm/poses.h"
#include "pm/scene.h"
#include "pm/wedge_attributes.h"

namespace pm::detail {

// 3x4 affine matrix, row-major: y = M [x;1].
struct Affine {
  double m[12];
};

// Symmetric 4x4 quadric [[A, b], [b^T, c]] plus the area it integrates (for a mean distance).
struct Quadric {
  double a00 = 0, a01 = 0, a02 = 0, a11 = 0, a12 = 0, a22 = 0;
  double b0 = 0, b1 = 0, b2 = 0, c = 0;
  double area = 0;
  void add(const Quadric& q);
  void add_plane(const glm::dvec3& n, double d, double weight);  // weight * (n.x + d)^2
  double eval(const glm::dvec3& y) const;
};

// One wedge of a domain: a corner attribute set at a welded vertex.
struct DomainWedge {
  uint32_t vertex = 0;
  uint16_t primitive = 0;  // index into Domain::primitives
  glm::vec3 normal{0.0f};
  glm::vec2 uv{0.0f};
  std::vector<float> attrs;  // Domain::attributes layout
};

// The primitives sharing one skin, welded into one connectivity domain.
struct Domain {
  int skin = -1;
  std::vector<int> primitives;            // indices into Scene::primitives
  bool has_normals = false, has_uvs = false;
  int influence_sets = 0;                 // output JOINTS_n sets (0 static)
  int influence_limit = 0;                // 4 * influence_sets
  AttributeLayout attributes;             // everything else the wedges carry
  // Welded vertices.
  std::vector<glm::dvec3> positions;
  std::vector<JointSet> joints;           // pruned to influence_limit, sorted by weight
  std::vector<WeightSet> weights;         // renormalised to sum 1
  std::vector<DomainWedge> wedges;        // deduplicated
  std::vector<std::array<uint32_t, 3>> face_wedges;  // per face, its three wedges
  std::size_t degenerate_dropped = 0;
};

// Collects the domains of a scene and welds them.
std::vector<Domain> make_domains(const Scene& scene);

// Keeps the `limit` largest weights, renormalises them to sum 1 (sorted descending).
void prune_influences(JointSet& joints, WeightSet& weights, int limit);

// One recorded edge collapse (fine -> coarse).
struct CornerEdit {
  uint32_t face, corner, before, after;
};
struct Ecol {
  std::vector<uint32_t> removed_faces;     // faces deleted by the collapse
  std::vector<CornerEdit> edits;           // corners of surviving faces that changed wedge
  std::vector<std::pair<uint32_t, uint32_t>> parents;  // (retired wedge, wedge that replaces it)
  float error = 0.0f;                      // deviation estimate, model units
  // Growth of the squared error summed over the mesh (area x squared distance, mean over the
  // poses, model units^4): adds up over collapses and domains, so budgets are split by it.
  double cost = 0.0;
};

// A wedge with everything it carries, as the stream stores it.
struct FullWedge {
  glm::vec3 position{0.0f};
  glm::vec3 normal{0.0f};
  glm::vec2 uv{0.0f};
  JointSet joints{};
  WeightSet weights{};
  uint16_t primitive = 0;
  std::vector<float> attrs;  // Domain::attributes layout
};

struct Simplified {
  // Every wedge ever created: the domain's first, then new ones in creation order.
  std::vector<FullWedge> wedges;
  std::vector<std::array<uint32_t, 3>> face_wedges;  // current (final) wedges of each face
  std::vector<uint8_t> face_alive;
  std::vector<Ecol> ecols;
  std::size_t locked_vertices = 0;
  std::size_t non_manifold_faces = 0;
};

// Skinning matrices per pose for the domain's skin, as affine 3x4 (bind = identity).
using PoseJoints = std::vector<std::vector<Affine>>;

// `morph`: each vertex's morph displacement in each pose (vertex * poses + pose, bind space, added
// before skinning), empty for none. The domain's vertex, wedge and face arrays move into the
// simplifier's mesh (they would be a second copy of it to the end); what describes the domain
// (skin, primitives, attribute layout, influence limit) stays for make_stream.
Simplified simplify(Domain& domain, const PoseJoints& poses, const BuildOptions& options,
                    const std::vector<glm::dvec3>& morph = {});

// Node world matrices of the poses that can stretch a domain: the rest pose and the training
// frames among `poses`.
std::vector<std::vector<glm::mat4>> scale_poses(const Scene& scene, const std::vector<PoseSpec>& poses);
// Mesh units -> world units for the errors of a static `domain`: the largest stretch of its node's
// world matrix over `globals` (from scale_poses()); 1 when nothing places it, and 1 for a skinned
// domain, whose training poses are world space already.
double world_scale(const Scene& scene, const Domain& domain, const std::vector<std::vector<glm::mat4>>& globals);
// The bind pose of a skinned domain as the world sees its size: the largest stretch of its used
// joints' skinning matrices at rest (e.g. 100 for a mesh authored in centimetres under a x100
// node), 1 when within 1e-3 of 1. The bind (and morph) poses are s * identity, so that every
// pose's error is in world units.
double bind_pose_scale(const Scene& scene, const Domain& domain);

// Turns the collapse record into the coarse-to-fine vertex-split stream.
ProgressiveMesh make_stream(const Scene& scene, const Domain& domain, const Simplified& s);

}  // namespace pm::detail
