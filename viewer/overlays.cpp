#include "overlays.h"

#include <algorithm>
#include <cstdlib>

#include "pm/skeleton.h"

namespace pmview {

std::vector<float> collapse_highlight(const DomainView& d) {
  std::vector<float> v = d.face_level;
  std::size_t L = d.lod->level();
  if (L == 0) return v;
  const pm::ProgressiveMesh& pm = *d.pm;
  for (uint32_t c = pm.corner_offsets[L - 1]; c < pm.corner_offsets[L]; ++c) v[pm.corners[c].corner / 3] = 3.0f;
  // Faces of split L-1 are the last slots of their primitives.
  std::vector<uint32_t> live(pm.primitives.size());
  for (std::size_t p = 0; p < live.size(); ++p) live[p] = d.lod->active_faces(p);
  for (uint32_t f = pm.face_offsets[L]; f-- > pm.face_offsets[L - 1];) {
    int p = pm.primitive_of_wedge(pm.face_wedges[3 * f]);
    v[pm.primitives[std::size_t(p)].face_begin + --live[std::size_t(p)]] = 2.0f;
  }
  return v;
}

namespace {

// Wedge w of domain d where the renderer draws it now (skinned, or by its primitive's node).
glm::vec3 posed_wedge(const ViewModel& model, const DomainView& d, uint32_t w) {
  const pm::ProgressiveMesh& pm = *d.pm;
  const glm::vec3 p = d.morph ? d.morph->positions()[w] : pm.positions[w];
  if (pm.skin >= 0)
    return model.offset() + pm::skin_point(model.palette(pm.skin), pm.joints[w], pm.weights[w], pm::kMaxInfluences, p);
  const int prim = pm.primitive_of_wedge(w), sp = prim >= 0 ? d.scene_primitive[std::size_t(prim)] : -1;
  const int node = sp >= 0 ? model.scene().primitives[std::size_t(sp)].node : -1;
  return model.offset() + (node >= 0 ? glm::vec3(model.node_globals()[std::size_t(node)] * glm::vec4(p, 1)) : p);
}

void add_distinct(std::vector<uint32_t>* v, uint32_t w) {
  if (std::find(v->begin(), v->end(), w) == v->end()) v->push_back(w);
}

}  // namespace

NextCollapse next_collapse(const ViewModel& model) {
  NextCollapse n;
  if (model.level() == 0 || model.domains().empty()) return n;
  n.domain = model.order().domain_of(model.level() - 1);
  const DomainView& d = model.domains()[n.domain];
  const pm::ProgressiveMesh& pm = *d.pm;
  if (d.lod->level() == 0) return n;
  n.any = true;
  n.split = d.lod->level() - 1;
  n.error = n.split < pm.errors.size() ? pm.errors[n.split] : 0.0f;
  n.cost = n.split < pm.costs.size() ? pm.costs[n.split] : -1.0f;
  std::vector<uint32_t> all;
  for (uint32_t c = pm.corner_offsets[n.split]; c < pm.corner_offsets[n.split + 1]; ++c) {
    add_distinct(&n.coarse, pm.corners[c].coarse);
    add_distinct(&n.fine, pm.corners[c].fine);
    ++n.corners_moved;
  }
  n.faces_removed = pm.face_offsets[n.split + 1] - pm.face_offsets[n.split];
  all = n.coarse;
  for (uint32_t w : n.fine) add_distinct(&all, w);
  for (uint32_t f = 3 * pm.face_offsets[n.split]; f < 3 * pm.face_offsets[n.split + 1]; ++f) add_distinct(&all, pm.face_wedges[f]);
  glm::vec3 lo(INFINITY), hi(-INFINITY);
  for (uint32_t w : all) {
    const glm::vec3 p = posed_wedge(model, d, w);
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  if (lo.x <= hi.x) n.where = Sphere{0.5f * (lo + hi), 0.5f * glm::length(hi - lo), lo.y};
  return n;
}

std::vector<glm::vec3> skeleton_lines(const ViewModel& model) {
  std::vector<glm::vec3> out;
  const pm::Scene& s = model.scene();
  const auto& g = model.node_globals();
  for (const pm::Skin& skin : s.skins) {
    for (int j : skin.joints) {
      int parent = s.nodes[std::size_t(j)].parent;
      if (parent < 0 || std::find(skin.joints.begin(), skin.joints.end(), parent) == skin.joints.end()) continue;
      out.push_back(glm::vec3(g[std::size_t(parent)][3]) + model.offset());
      out.push_back(glm::vec3(g[std::size_t(j)][3]) + model.offset());
    }
  }
  return out;
}

int heaviest_joint(const ViewModel& model) {
  if (model.scene().skins.empty()) return 0;
  std::vector<double> sum(model.scene().skins[0].joints.size(), 0.0);
  auto add = [&](const std::vector<pm::JointSet>& joints, const std::vector<pm::WeightSet>& weights) {
    for (std::size_t v = 0; v < std::min(joints.size(), weights.size()); ++v)
      for (int k = 0; k < pm::kMaxInfluences; ++k)
        if (joints[v][std::size_t(k)] < sum.size()) sum[joints[v][std::size_t(k)]] += weights[v][std::size_t(k)];
  };
  for (const DomainView& d : model.domains())
    if (d.pm->skin == 0) add(d.pm->joints, d.pm->weights);
  for (int p : model.plain_primitives()) {
    const pm::Primitive& q = model.scene().primitives[std::size_t(p)];
    if (q.skin == 0) add(q.joints, q.weights);
  }
  return int(std::max_element(sum.begin(), sum.end()) - sum.begin());
}

double difference_overlay(const std::vector<uint8_t>& a, std::vector<uint8_t>* b, int tolerance) {
  std::size_t n = 0, pixels = std::min(a.size(), b->size()) / 4;
  for (std::size_t i = 0; i < pixels; ++i) {
    uint8_t* q = b->data() + 4 * i;
    bool differs = false;
    for (int k = 0; k < 3; ++k) differs |= std::abs(int(a[4 * i + k]) - int(q[k])) > tolerance;
    n += differs;
    q[0] = 255, q[1] = 30, q[2] = 30, q[3] = differs ? 200 : 0;
  }
  return pixels ? double(n) / double(pixels) : 0.0;
}

}  // namespace pmview
