// The static progressive mesh of one domain (the primitives that share one skin): a base mesh and
// a stream of vertex splits, coarse to fine. Immutable once built or loaded; LodState walks it.
//
// Indices: wedges (glTF vertices) are numbered across the domain, primitive by primitive
// (primitive p owns [wedge_begin, wedge_begin + wedge_count)); within a primitive, base wedges come
// first, then the wedges vertex splits activate, in split order. Faces are numbered the same way:
// primitive p owns face slots [face_begin, face_begin + face_count); its first base_faces slots are
// the base mesh, the rest are filled in split order. Corner c of face slot f is 3 * f + c.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "pm/error.h"
#include "pm/scene.h"

namespace pm {

constexpr uint32_t kNoParent = 0xffffffffu;

struct PmPrimitive {
  int mesh = -1;            // glTF mesh index
  int primitive = -1;       // primitive index within it
  int material = -1;
  uint32_t wedge_begin = 0, wedge_count = 0, base_wedges = 0;
  uint32_t face_begin = 0, face_count = 0, base_faces = 0;
  // Per entry of ProgressiveMesh::attributes: 1 if this primitive has it (its wedges hold
  // defaults for the ones it lacks, which outputs do not write).
  std::vector<uint8_t> has_attribute;
};

// One corner whose wedge differs between the coarse and the fine side of a split.
struct CornerChange {
  uint32_t corner;  // 3 * face slot + k
  uint32_t coarse;  // wedge before the split (after the collapse)
  uint32_t fine;    // wedge after the split
};

struct ProgressiveMesh {
  int skin = -1;  // -1: static mesh
  std::vector<PmPrimitive> primitives;

  // Every wedge that is ever active, in the order above.
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;  // empty if the source had none
  std::vector<glm::vec2> uvs;      // empty if the source had none
  int influence_sets = 0;          // 0 .. kMaxInfluenceSets (4 influences each)
  std::vector<JointSet> joints;    // per wedge (empty if static)
  std::vector<WeightSet> weights;  // per wedge, sum 1, at most 4 * influence_sets non-zero
  // Every other attribute and morph target delta of the domain's primitives (the union), each
  // with `components` values per wedge.
  std::vector<VertexAttribute> attributes;
  // Per wedge: the wedge it splits from (for a new face's apex corner that no coarser face uses,
  // a drawn wedge of the same vertex; itself where the coarser mesh has nothing there, as when a
  // small closed piece collapsed away), kNoParent for base wedges.
  std::vector<uint32_t> parent;

  std::vector<uint32_t> base_indices;  // 3 per base face, primitive by primitive

  // Split i (0 = first split applied to the base mesh) changes corners
  // corners[corner_offsets[i] .. corner_offsets[i+1]) and adds faces
  // face_wedges[3*face_offsets[i] .. 3*face_offsets[i+1]), each appended to the primitive that
  // owns its wedges.
  std::vector<uint32_t> corner_offsets;  // vsplit_count() + 1
  std::vector<CornerChange> corners;
  std::vector<uint32_t> face_offsets;    // vsplit_count() + 1
  std::vector<uint32_t> face_wedges;
  // Geometric error (world units: the builder scales the mesh-space error by the domain's node
  // or joint transform) of the level just before split i, non-increasing in i: the error that is
  // omitted while split i is not applied.
  std::vector<float> errors;
  // Optional (empty, or one per split, non-negative and non-increasing): the squared error,
  // area x squared distance in world units^4 averaged over the training poses, that split i takes
  // away per triangle it adds. Triangle budgets over several domains go to the largest first
  // (SplitOrder), which keeps the least squared error summed over the model.
  std::vector<float> costs;

  std::size_t vsplit_count() const { return errors.size(); }
  std::size_t wedge_count() const { return positions.size(); }
  std::size_t face_count() const;        // all slots (finest level)
  std::size_t base_face_count() const;
  int primitive_of_wedge(uint32_t w) const;  // -1 if out of range
};

// Per wedge, the file's TANGENT (xyz, handedness w) from pm.attributes; (0, 0, 0, 0) for the
// wedges of primitives without one (a renderer then derives a frame). Empty if no primitive has one.
std::vector<glm::vec4> wedge_tangents(const ProgressiveMesh& pm);

// Checks every count, offset and index (wedges in range, faces' wedges in one primitive, corners
// in live slots at their split, slots never overflowing a primitive, errors finite). Untrusted
// streams go through this before a LodState may walk them.
Expected<bool> validate(const ProgressiveMesh& pm);

// The mesh at `level` splits (0 .. vsplit_count()), computed from scratch in O(stream size), as a
// LodState at that level would hold it: indices has face_count() slots (global wedge ids, unused
// slots 0); primitive p draws indices[3*face_begin .. 3*(face_begin + active_faces[p])).
// `pm` must have passed validate().
struct LevelMesh {
  std::vector<uint32_t> indices;
  std::vector<uint32_t> active_faces;  // per primitive
};
LevelMesh level_mesh(const ProgressiveMesh& pm, std::size_t level);

}  // namespace pm
