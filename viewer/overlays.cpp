#include "overlays.h"

#include <algorithm>
#include <cstdlib>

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
