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

struct Sphere {
  glm::vec3 center{0};
  float radius = 1;
  float floor = -1;  // the lowest y of what it bounds (the ground under the model)
};

struct DomainView {
  const pm::ProgressiveMesh* pm = nullptr;
  std::unique_ptr<pm::LodState> lod;
  std::unique_ptr<pm::Geomorph> morph;  // null for a crowd instance: levels pop, vertices are shared
  std::vector<int> scene_primitive;  // per PmPrimitive: index into scene.primitives
  std::vector<float> face_level;     // per face slot: -1 base, else (split + 1) / vsplit_count
  std::vector<uint32_t> live_wedges;  // per domain level 0 .. vsplit_count: wedges brought in so far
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
  // The bounding sphere over `samples` frames of clip (evenly spaced, both ends included; the rest
  // pose for clip < 0), model units: what the camera frames so an animation stays in view.
  Sphere clip_sphere(int clip, int samples = 24) const;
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
  // Morph target weights of a node's mesh in the current pose (empty: none).
  const std::vector<float>& morph_weights(int node) const {
    static const std::vector<float> none;
    return node >= 0 && std::size_t(node) < morph_.size() ? morph_[std::size_t(node)] : none;
  }
  void set_morph_weights(int node, std::vector<float> weights) { morph_.at(std::size_t(node)) = std::move(weights); }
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
  // True while a geomorph is in flight: triangles() then lags level() (a collapse applies when
  // its wedges arrive) for up to the geomorph time.
  bool morphing() const;
  // Wedges (glTF vertices) the splits up to the level have brought in, the base mesh's included:
  // the vertex count a buffer for this level alone would hold (at most; a split may retire one).
  std::size_t vertices() const;
  std::size_t full_triangles() const;

 private:
  void init();
  // Bounds (lo, hi) of every primitive as drawn with these node globals and skin palettes.
  void pose_bounds(const std::vector<glm::mat4>& globals, const std::vector<std::vector<glm::mat4>>& palettes, glm::vec3* lo,
                   glm::vec3* hi) const;
  std::shared_ptr<const pm::Container> c_;
  std::vector<DomainView> domains_;
  std::vector<int> plain_;
  pm::SplitOrder order_;
  std::size_t level_ = 0;
  glm::vec3 center_{0};
  float radius_ = 1, floor_ = -1;
  std::vector<glm::mat4> globals_;
  std::vector<std::vector<glm::mat4>> palettes_;
  std::vector<std::vector<float>> morph_;  // per node
  float geomorph_seconds_ = 0.3f;
  glm::vec3 offset_{0};
  bool started_ = false;  // the first update jumps to its level (no geomorph up from the base mesh)
};

// Loads FILE through pm::open_model. `note` (optional) gets a hint for a plain glTF (no LOD).
std::unique_ptr<ViewModel> load_model(const std::string& path, float geomorph_seconds, std::string* error,
                                      std::string* note = nullptr, const pm::LoadOptions& options = {});

}  // namespace pmview
