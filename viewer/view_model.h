// What the viewer shows, without GL: the scene, one LodState + Geomorph per PM domain, the pose
// (clip, time) and the joint palettes. The renderer uploads what this hands out.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "pm/container.h"
#include "pm/geomorph.h"
#include "pm/lod_state.h"
#include "pm/select.h"
#include "pm/split_order.h"

namespace pmview {

struct DomainView {
  const pm::ProgressiveMesh* pm = nullptr;
  std::unique_ptr<pm::LodState> lod;
  std::unique_ptr<pm::Geomorph> morph;  // null for a crowd instance: levels pop, vertices are shared
  std::vector<int> scene_primitive;  // per PmPrimitive: index into scene.primitives
  std::vector<float> face_level;     // per face slot: -1 base, else (split + 1) / vsplit_count
};

// kChain: what a discrete LOD chain (pmbuild --lods, MSFT_lod) draws at the same pixel error:
// the auto level rounded up to the next of the chain's levels (chain fractions of the finest
// triangle count, as the container writer picks them, plus the finest level).
enum class LodMode { kAuto, kFull, kLevel, kTriangles, kChain };

struct LodSettings {
  LodMode mode = LodMode::kAuto;
  std::size_t value = 0;  // level (kLevel) or triangle budget (kTriangles)
  std::vector<float> chain;  // kChain: fractions of the finest triangle count
  pm::SelectOptions select;
  bool geomorph = true;
};

class ViewModel {
 public:
  // A container (PM domains refine and coarsen) or a plain scene (every primitive drawn as is).
  explicit ViewModel(pm::Container container, float geomorph_seconds = 0.3f);
  explicit ViewModel(pm::Scene scene);
  // Another instance of a loaded model (a crowd): the container is shared; geomorph_seconds < 0
  // gives no Geomorph (levels pop; the renderer then shares the vertex buffers).
  ViewModel(std::shared_ptr<const pm::Container> container, float geomorph_seconds);
  std::shared_ptr<const pm::Container> shared_container() const { return c_; }

  const pm::Scene& scene() const { return c_->scene; }
  const pm::Container& container() const { return *c_; }
  std::vector<DomainView>& domains() { return domains_; }
  const std::vector<DomainView>& domains() const { return domains_; }
  const std::vector<int>& plain_primitives() const { return plain_; }  // not in any PM domain

  // Bind-pose bounding sphere of every primitive (model units).
  glm::vec3 center() const { return center_; }
  float radius() const { return radius_; }
  // Where the renderer places the model in the world (a crowd's grid cell).
  glm::vec3 offset() const { return offset_; }
  void set_offset(glm::vec3 o) { offset_ = o; }

  // Poses the scene: clip < 0 is the rest pose; t in seconds (clamped to the clip).
  void set_pose(int clip, float t);
  // Poses the scene with explicit skinning matrices for skin 0 (tests), or world matrices per node.
  void set_node_globals(std::vector<glm::mat4> globals);
  // Replaces one skin's palette for the current pose (a training pose, a test's matrices).
  void set_skin_palette(int skin, std::vector<glm::mat4> joints) { palettes_[std::size_t(skin)] = std::move(joints); }
  const std::vector<glm::mat4>& node_globals() const { return globals_; }
  // Joint palette of a skin (J_j = G(joint_j) * IBM_j) for the current pose.
  const std::vector<glm::mat4>& palette(int skin) const { return palettes_[std::size_t(skin)]; }

  // The model's levels: every domain's splits in one order by world-space error, so a level (the
  // slider, `,` and `.`, the capture, LodSettings::value) means one thing over every domain.
  const pm::SplitOrder& order() const { return order_; }
  std::size_t level() const { return level_; }  // the model level the domains head for
  std::size_t max_level() const { return order_.max_level(); }
  // level_errors()[k]: the error omitted at model level k (world units, non-increasing).
  const std::vector<float>& level_errors() const { return order_.errors(); }

  // Moves every domain towards the model level `lod` asks for at camera distance `distance`
  // (world units, to the bounding sphere's surface; one pixel budget for every domain); returns
  // the splits + collapses applied.
  std::size_t update_lod(const LodSettings& lod, float distance, float dt);
  std::size_t triangles() const;  // live triangles, PM domains and plain primitives
  std::size_t full_triangles() const;

 private:
  void init();
  std::shared_ptr<const pm::Container> c_;
  std::vector<DomainView> domains_;
  std::vector<int> plain_;
  pm::SplitOrder order_;
  std::size_t level_ = 0;
  glm::vec3 center_{0};
  float radius_ = 1;
  std::vector<glm::mat4> globals_;
  std::vector<std::vector<glm::mat4>> palettes_;
  float geomorph_seconds_ = 0.3f;
  glm::vec3 offset_{0};
  bool started_ = false;  // the first update jumps to its level (no geomorph up from the base mesh)
};

}  // namespace pmview
