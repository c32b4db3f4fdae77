#include "view_model.h"

#include <algorithm>
#include <cmath>

#include "pm/skeleton.h"

namespace pmview {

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
  for (const pm::ProgressiveMesh& pm : c_->domains) {
    const std::size_t di = domains_.size();
    DomainView d;
    d.pm = &pm;
    d.lod = std::make_unique<pm::LodState>(pm);
    if (geomorph_seconds_ >= 0) d.morph = std::make_unique<pm::Geomorph>(pm, *d.lod, pm::GeomorphOptions{geomorph_seconds_});
    for (const pm::PmPrimitive& pp : pm.primitives) {
      int found = -1;
      for (std::size_t i = 0; i < s.primitives.size(); ++i)
        if (s.primitives[i].mesh == pp.mesh && s.primitives[i].index == pp.primitive) found = int(i);
      d.scene_primitive.push_back(found);
      if (found >= 0) in_pm[std::size_t(found)] = 1;
    }
    d.face_level.assign(pm.face_count(), -1.0f);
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
  glm::vec3 lo(INFINITY), hi(-INFINITY);
  for (const pm::Primitive& p : s.primitives) {
    glm::mat4 m = p.skin >= 0 || p.node < 0 ? glm::mat4(1) : globals_[std::size_t(p.node)];
    for (std::size_t v = 0; v < p.positions.size(); ++v) {
      glm::vec3 x = p.skin >= 0 ? pm::skin_point(palettes_[std::size_t(p.skin)], p.joints[v], p.weights[v], pm::kMaxInfluences, p.positions[v])
                                : glm::vec3(m * glm::vec4(p.positions[v], 1));
      lo = glm::min(lo, x);
      hi = glm::max(hi, x);
    }
  }
  if (lo.x <= hi.x) {
    center_ = 0.5f * (lo + hi);
    radius_ = std::max(1e-6f, 0.5f * glm::length(hi - lo));
  }
}

void ViewModel::set_pose(int clip, float t) {
  const pm::Scene& s = c_->scene;
  pm::LocalPose pose = clip >= 0 && clip < int(s.clips.size()) ? pm::sample_clip(s, clip, t) : pm::rest_pose(s);
  set_node_globals(pm::global_transforms(s, pose));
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

std::size_t ViewModel::full_triangles() const {
  std::size_t n = 0;
  for (const DomainView& d : domains_) n += d.pm->face_count();
  for (int p : plain_) n += c_->scene.primitives[std::size_t(p)].indices.size() / 3;
  return n;
}

}  // namespace pmview
