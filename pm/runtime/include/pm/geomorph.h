// Geomorphs (Hoppe 1996; Houle and Poulin's smooth transitions): instead of popping, a wedge a
// split activates moves from its parent (ProgressiveMesh::parent) to its own position over a
// short time, and before a collapse the wedges it retires move back onto their parents. Positions,
// normals, tangents, skinning influences and morph target deltas are blended, so at blend 0 the fine mesh draws exactly the
// coarse mesh's surface, in the bind pose and in every skinned pose. Standard library + GLM only:
// the renderer uploads the arrays this hands out.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pm/lod_state.h"
#include "pm/progressive_mesh.h"

namespace pm {

struct GeomorphOptions {
  float duration = 0.3f;  // seconds for one blend from 0 to 1; <= 0 makes every change instant
};

class Geomorph {
 public:
  // Drives `lod` (which must be over `pm`); both must outlive this. Starts with nothing blending
  // at lod's current level.
  Geomorph(const ProgressiveMesh& pm, LodState& lod, GeomorphOptions options = {});

  // Heads for `level` (clamped to 0 .. vsplit_count()). Refining applies the splits to lod at
  // once and starts their new wedges at their parents; coarsening starts the retired wedges
  // towards their parents and applies each collapse to lod when its wedges arrive. Any sequence
  // of targets is allowed: a reversal turns the blends that are under way around.
  // O(splits between the old and the new target).
  void set_target(std::size_t level);
  std::size_t target() const { return target_; }

  // Advances every blend by dt seconds and applies the collapses whose blends finished.
  // O(wedges blending).
  void update(float dt);
  // Completes every blend now (lod ends at target()).
  void finish();
  bool blending() const { return !morphing_.empty() || lod_->level() != target_; }

  // Sets the blend of every wedge activated by splits [from, to) to u (0 = at the parent, 1 = own
  // attributes) and holds it there (until set_target() or update() moves it). Requires
  // to <= lod.level(). For tests and the inspector.
  void set_blend(std::size_t from, std::size_t to, float u);

  // Per wedge (ProgressiveMesh order), the attributes to draw: equal to pm's own arrays for
  // every wedge not blending. joints()/weights() are empty for a static mesh; for a skinned one
  // they hold up to kMaxInfluences per wedge (the union of both ends, the largest renormalised).
  const std::vector<glm::vec3>& positions() const { return positions_; }
  const std::vector<glm::vec3>& normals() const { return normals_; }
  // wedge_tangents(pm) blended like the normals (xyz mixed and renormalised, the handedness of
  // the nearer end); empty when the PM has no TANGENT.
  const std::vector<glm::vec4>& tangents() const { return tangents_; }
  const std::vector<JointSet>& joints() const { return joints_; }
  const std::vector<WeightSet>& weights() const { return weights_; }
  // pm's morph target deltas (its attributes of kind kMorph, in their order) blended like the
  // positions, so that at blend 0 a morphed pose also draws the coarse level's surface.
  const std::vector<VertexAttribute>& morph_deltas() const { return morph_deltas_; }

  // Wedges written since clear_dirty() (begin == end when clean).
  LodState::Range dirty() const { return dirty_; }
  void clear_dirty() { dirty_ = LodState::Range{}; }

  // The split that activates wedge w (vsplit_count() for base wedges).
  std::size_t activating_split(uint32_t w) const { return activation_[w]; }

 private:
  void add(uint32_t w, float blend, int8_t dir);
  void evaluate();
  void reset(uint32_t w);
  void touch(uint32_t w);

  const ProgressiveMesh* pm_;
  LodState* lod_;
  GeomorphOptions options_;
  std::size_t target_ = 0;
  std::vector<uint32_t> source_;       // per wedge: what it blends from (parent, or see the .cpp)
  std::vector<uint32_t> activation_;   // per wedge: activating split, or vsplit_count() for base
  std::vector<uint32_t> split_begin_;  // CSR: wedges activated by split i
  std::vector<uint32_t> split_wedges_;
  std::vector<float> blend_;           // per wedge, 1 when not blending
  std::vector<int8_t> dir_;            // per wedge: +1 towards own, -1 towards parent, 0 held
  std::vector<uint8_t> listed_;        // per wedge: in morphing_
  std::vector<uint32_t> morphing_;     // wedges blending, evaluated parents first
  bool order_dirty_ = false;
  std::vector<glm::vec3> positions_, normals_;
  std::vector<glm::vec4> own_tangents_, tangents_;
  std::vector<JointSet> joints_;
  std::vector<WeightSet> weights_;
  std::vector<VertexAttribute> morph_deltas_;
  std::vector<std::size_t> morph_source_;  // per entry of morph_deltas_: its index in pm.attributes
  LodState::Range dirty_;
};

}  // namespace pm
