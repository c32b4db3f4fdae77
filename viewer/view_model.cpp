#include "view_model.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "pm/poses.h"
#include "pm/skeleton.h"

namespace pmview {
namespace {

// Per level of pm, the wedges its mesh uses: the base wedges, then each split's new ones.
std::vector<uint32_t> live_wedges(const pm::ProgressiveMesh& pm) {
  uint32_t n = 0;
  for (const pm::PmPrimitive& p : pm.primitives) n += p.base_wedges;
  std::vector<uint8_t> seen(pm.wedge_count(), 0);
  auto add = [&](uint32_t w) {
    const int p = pm.primitive_of_wedge(w);
    if (p < 0 || seen[w]) return;
    seen[w] = 1;
    n += w - pm.primitives[std::size_t(p)].wedge_begin >= pm.primitives[std::size_t(p)].base_wedges;
  };
  std::vector<uint32_t> out{n};
  for (std::size_t i = 0; i < pm.vsplit_count(); ++i) {
    for (uint32_t c = pm.corner_offsets[i]; c < pm.corner_offsets[i + 1]; ++c) add(pm.corners[c].fine);
    for (uint32_t f = 3 * pm.face_offsets[i]; f < 3 * pm.face_offsets[i + 1]; ++f) add(pm.face_wedges[f]);
    out.push_back(n);
  }
  return out;
}

}  // namespace

ViewModel::ViewModel(pm::Container container, float geomorph_seconds)
    : c_(std::make_shared<pm::Container>(std::move(container))), geomorph_seconds_(geomorph_seconds) {
  init();
}

ViewModel::ViewModel(pm::Scene scene) {
  auto c = std::make_shared<pm::Container>();
  c->scene = std::move(scene);
  c_ = std::move(c);
  init();
}

ViewModel::ViewModel(std::shared_ptr<const pm::Container> container, float geomorph_seconds)
    : c_(std::move(container)), geomorph_seconds_(geomorph_seconds) {
  init();
}

void ViewModel::init() {
  const pm::Scene& s = c_->scene;
  order_ = pm::SplitOrder(c_->domains);
  std::vector<uint8_t> in_pm(s.primitives.size(), 0);
  std::map<std::pair<int, int>, int> by_key;  // (mesh, primitive) -> scene primitive: no scan per PM primitive
  for (std::size_t i = 0; i < s.primitives.size(); ++i) by_key.emplace(std::pair{s.primitives[i].mesh, s.primitives[i].index}, int(i));
  for (const pm::ProgressiveMesh& pm : c_->domains) {
    const std::size_t di = domains_.size();
    DomainView d;
    d.pm = &pm;
    d.lod = std::make_unique<pm::LodState>(pm);
    if (geomorph_seconds_ >= 0) d.morph = std::make_unique<pm::Geomorph>(pm, *d.lod, pm::GeomorphOptions{geomorph_seconds_});
    for (const pm::PmPrimitive& pp : pm.primitives) {
      const auto it = by_key.find({pp.mesh, pp.primitive});
      const int found = it == by_key.end() ? -1 : it->second;
      d.scene_primitive.push_back(found);
      if (found >= 0) in_pm[std::size_t(found)] = 1;
    }
    d.face_level.assign(pm.face_count(), -1.0f);
    d.live_wedges = live_wedges(pm);
    std::vector<uint32_t> next(pm.primitives.size());
    for (std::size_t p = 0; p < pm.primitives.size(); ++p) next[p] = pm.primitives[p].face_begin + pm.primitives[p].base_faces;
    for (std::size_t i = 0; i < pm.vsplit_count(); ++i)
      for (uint32_t f = pm.face_offsets[i]; f < pm.face_offsets[i + 1]; ++f) {
        int p = pm.primitive_of_wedge(pm.face_wedges[3 * f]);
        // The model level at which the face vanishes, over the model's levels.
        d.face_level[next[std::size_t(p)]++] = float(order_.model_split(di, i) + 1) / float(order_.max_level());
      }
    domains_.push_back(std::move(d));
  }
  // Plain primitives are drawn when their node is in the scene: an MSFT_lod chain's coarser
  // meshes hang from nodes outside it (the container's --lods), so they are not drawn on top.
  std::vector<uint8_t> in_scene(s.nodes.size(), 0);
  std::vector<int> stack(s.roots.begin(), s.roots.end());
  while (!stack.empty()) {
    int n = stack.back();
    stack.pop_back();
    if (n < 0 || n >= int(s.nodes.size()) || in_scene[std::size_t(n)]) continue;
    in_scene[std::size_t(n)] = 1;
    for (int c : s.nodes[std::size_t(n)].children) stack.push_back(c);
  }
  for (std::size_t i = 0; i < s.primitives.size(); ++i)
    if (!in_pm[i] && (s.primitives[i].node < 0 || in_scene[std::size_t(s.primitives[i].node)])) plain_.push_back(int(i));
  set_pose(-1, 0.0f);
  // Bounding sphere of the bind (or rest) pose, as drawn: skinned positions at rest.
  glm::vec3 lo, hi;
  pose_bounds(globals_, palettes_, &lo, &hi);
  if (lo.x <= hi.x) {
    center_ = 0.5f * (lo + hi);
    radius_ = std::max(1e-6f, 0.5f * glm::length(hi - lo));
    floor_ = lo.y;
  }
}

void ViewModel::pose_bounds(const std::vector<glm::mat4>& globals, const std::vector<std::vector<glm::mat4>>& palettes, glm::vec3* lo,
                            glm::vec3* hi) const {
  *lo = glm::vec3(INFINITY);
  *hi = glm::vec3(-INFINITY);
  for (const pm::Primitive& p : c_->scene.primitives) {
    glm::mat4 m = p.skin >= 0 || p.node < 0 ? glm::mat4(1) : globals[std::size_t(p.node)];
    for (std::size_t v = 0; v < p.positions.size(); ++v) {
      glm::vec3 x = p.skin >= 0 ? pm::skin_point(palettes[std::size_t(p.skin)], p.joints[v], p.weights[v], pm::kMaxInfluences, p.positions[v])
                                : glm::vec3(m * glm::vec4(p.positions[v], 1));
      *lo = glm::min(*lo, x);
      *hi = glm::max(*hi, x);
    }
  }
}

Sphere ViewModel::clip_sphere(int clip, int samples) const {
  const pm::Scene& s = c_->scene;
  if (clip < 0 || clip >= int(s.clips.size())) return Sphere{center_, radius_, floor_};
  const pm::Clip& c = s.clips[std::size_t(clip)];
  const int n = std::max(samples, 2);
  glm::vec3 lo(INFINITY), hi(-INFINITY);
  std::vector<std::vector<glm::mat4>> palettes(s.skins.size());
  for (int i = 0; i < n; ++i) {
    const float t = c.start + (c.end - c.start) * float(i) / float(n - 1);
    const std::vector<glm::mat4> globals = pm::global_transforms(s, pm::sample_clip(s, clip, t));
    for (std::size_t k = 0; k < palettes.size(); ++k) palettes[k] = pm::joint_matrices(s, int(k), globals);
    glm::vec3 a, b;
    pose_bounds(globals, palettes, &a, &b);
    lo = glm::min(lo, a);
    hi = glm::max(hi, b);
  }
  if (!(lo.x <= hi.x)) return Sphere{center_, radius_, floor_};
  return Sphere{0.5f * (lo + hi), std::max(1e-6f, 0.5f * glm::length(hi - lo)), lo.y};
}

void ViewModel::set_pose(int clip, float t) {
  const pm::Scene& s = c_->scene;
  pm::LocalPose pose = clip >= 0 && clip < int(s.clips.size()) ? pm::sample_clip(s, clip, t) : pm::rest_pose(s);
  set_node_globals(pm::global_transforms(s, pose));
  pm::PoseSpec spec;  // the rest pose: default weights
  if (clip >= 0 && clip < int(s.clips.size())) {
    spec.kind = pm::PoseSpec::Kind::kFrame;
    spec.clip = clip;
    spec.time = t;
  }
  morph_.resize(s.nodes.size());
  for (std::size_t n = 0; n < s.nodes.size(); ++n) morph_[n] = pm::pose_morph_weights(s, int(n), spec);
}

void ViewModel::set_node_globals(std::vector<glm::mat4> globals) {
  globals_ = std::move(globals);
  palettes_.resize(c_->scene.skins.size());
  for (std::size_t k = 0; k < palettes_.size(); ++k) palettes_[k] = pm::joint_matrices(c_->scene, int(k), globals_);
}

namespace {
// The smallest chain level at or above `level` (the chain's levels: for each fraction f the
// smallest model level with at least f * finest triangles, as the container writer picks them,
// and the finest level).
std::size_t chain_level(const pm::SplitOrder& order, const std::vector<float>& fractions, std::size_t level) {
  std::size_t best = order.max_level();
  for (float f : fractions) {
    std::size_t l = order.level_with_fraction(double(f));
    if (l >= level) best = std::min(best, l);
  }
  return best;
}
}  // namespace

std::size_t ViewModel::update_lod(const LodSettings& o, float distance, float dt) {
  switch (o.mode) {
    case LodMode::kFull: level_ = order_.max_level(); break;
    case LodMode::kLevel: level_ = std::min(o.value, order_.max_level()); break;
    case LodMode::kTriangles: {
      std::size_t plain = 0;
      for (int p : plain_) plain += c_->scene.primitives[std::size_t(p)].indices.size() / 3;
      level_ = order_.level_for_triangles(o.value > plain ? o.value - plain : 0);
      break;
    }
    case LodMode::kAuto: level_ = pm::select_level(order_, distance, o.select, level_); break;
    case LodMode::kChain: level_ = chain_level(order_, o.chain, pm::select_level(order_, distance, o.select)); break;
  }
  std::size_t moved = 0;
  for (std::size_t i = 0; i < domains_.size(); ++i) {
    DomainView& d = domains_[i];
    const std::size_t target = order_.domain_level(i, level_);
    std::size_t before = d.lod->level();
    if (!d.morph) {
      d.lod->set_level(target);
    } else {
      d.morph->set_target(target);
      if (o.geomorph && started_)
        d.morph->update(dt);
      else
        d.morph->finish();
    }
    std::size_t after = d.lod->level();
    moved += after > before ? after - before : before - after;
  }
  started_ = true;
  return moved;
}

std::size_t ViewModel::triangles() const {
  std::size_t n = 0;
  for (const DomainView& d : domains_) n += d.lod->triangle_count();
  for (int p : plain_) n += c_->scene.primitives[std::size_t(p)].indices.size() / 3;
  return n;
}

std::size_t ViewModel::vertices() const {
  std::size_t n = 0;
  for (const DomainView& d : domains_) n += d.live_wedges[d.lod->level()];
  for (int p : plain_) n += c_->scene.primitives[std::size_t(p)].positions.size();
  return n;
}

bool ViewModel::morphing() const {
  for (const DomainView& d : domains_)
    if (d.morph && d.morph->blending()) return true;
  return false;
}

std::size_t ViewModel::full_triangles() const {
  std::size_t n = 0;
  for (const DomainView& d : domains_) n += d.pm->face_count();
  for (int p : plain_) n += c_->scene.primitives[std::size_t(p)].indices.size() / 3;
  return n;
}

std::unique_ptr<ViewModel> load_model(const std::string& path, float geomorph_seconds, std::string* error,
                                      std::string* note, const pm::LoadOptions& options) {
  // The one load path (pm::open_model): a file that lists the extension and fails validation is
  // an error with the reader's message, never shown at full detail as plain glTF.
  auto c = pm::open_model(path, options);
  if (!c) {
    *error = c.error().message;  // names the file already
    return nullptr;
  }
  if (c->domains.empty()) {
    if (note)
      *note = path + " has no " + std::string(pm::kExtensionName) +
              " extension: shown as it is, without continuous LOD (make a container with pmbuild -i " + path +
              " -o OUT.glb)";
    return std::make_unique<ViewModel>(std::move(c->scene));
  }
  return std::make_unique<ViewModel>(std::move(*c), geomorph_seconds);
}

}  // namespace pmview
