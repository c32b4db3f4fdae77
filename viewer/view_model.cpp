#include "view_model.h"

#include <algorithm>
#include <cmath>

#include "pm/skeleton.h"

namespace pmview {

ViewModel::ViewModel(pm::Container container, float geomorph_seconds)
    : c_(std::make_unique<pm::Container>(std::move(container))), geomorph_seconds_(geomorph_seconds) {
  init();
}

ViewModel::ViewModel(pm::Scene scene) : c_(std::make_unique<pm::Container>()) {
  c_->scene = std::move(scene);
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
    d.morph = std::make_unique<pm::Geomorph>(pm, *d.lod, pm::GeomorphOptions{geomorph_seconds_});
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
  for (std::size_t i = 0; i < s.primitives.size(); ++i)
    if (!in_pm[i]) plain_.push_back(int(i));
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
  }
  std::size_t moved = 0;
  for (std::size_t i = 0; i < domains_.size(); ++i) {
    DomainView& d = domains_[i];
    std::size_t before = d.lod->level();
    d.morph->set_target(order_.domain_level(i, level_));
    if (o.geomorph)
      d.morph->update(dt);
    else
      d.morph->finish();
    std::size_t after = d.lod->level();
    moved += after > before ? after - before : before - after;
  }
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
