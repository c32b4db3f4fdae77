// One collapse: its recorded error, the wedges it merges or copies, the connectivity update and
// the kinds around the kept vertex (see simplifier.h).
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "../edge_form.h"
#include "simplifier.h"

namespace pm::detail {

// Precondition: legal(a, b, place, j, w) just passed (it leaves the new vertex's poses in yc_);
// j, w: the new vertex's weights, blended at place.t_weight.
void Simplifier::collapse(uint32_t a, uint32_t b, const Place& place, const JointSet& j, const WeightSet& w) {
  Ecol ecol;
  // Recorded error: the worst pose's mean squared distance to the planes, as a distance.
  // Recorded cost: how much the collapse adds to the mesh's squared error, the new vertex's
  // quadrics at its poses less the endpoints' at theirs, mean over the poses.
  double worst = 0.0, added = 0.0;
  for (int p = 0; p < P_; ++p) {
    Quadric q = q_[a * P_ + p];
    q.add(q_[b * P_ + p]);
    const double e = q.eval(yc_[p]);
    if (q.area > 0.0) worst = std::max(worst, std::max(0.0, e) / q.area);
    added += e - q_[a * P_ + p].eval(y_[a * P_ + p]) - q_[b * P_ + p].eval(y_[b * P_ + p]);
  }
  ecol.error = float(std::sqrt(worst));
  ecol.cost = added / P_;
  edge_faces(a, b, &tmp_faces_);
  ecol.removed_faces = tmp_faces_;

  const glm::vec3 xf = glm::vec3(place.x);
  const bool moved = glm::dvec3(xf) != x_[b] || j != joints_[b] || w != weights_[b];
  auto new_wedge = [&](const FullWedge& like) {
    FullWedge o = like;
    o.position = xf;
    o.joints = j;
    o.weights = w;
    wedges_.push_back(o);
    wedge_vertex_.push_back(b);
    return uint32_t(wedges_.size() - 1);
  };
  std::unordered_map<uint32_t, uint32_t> map;  // retired wedge -> its replacement
  for (uint32_t f : tmp_faces_) {
    uint32_t wa = ~0u, wb = ~0u;
    for (int k = 0; k < 3; ++k) {
      if (fv_[f][k] == a) wa = fw_[f][k];
      if (fv_[f][k] == b) wb = fw_[f][k];
    }
    if (map.count(wa) && map.count(wb)) continue;
    // Wedge creation: the pair's corners on this face merge into one wedge, attributes lerped
    // with t (where x lies between a and b); new_wedge() above gives it the new position and skin.
    const FullWedge& A = wedges_[wa];
    const FullWedge& B = wedges_[wb];
    float t = float(place.t_attr);
    FullWedge mixed = B;
    mixed.normal = glm::mix(A.normal, B.normal, t);
    float len = glm::length(mixed.normal);
    mixed.normal = len > 0.0f ? mixed.normal / len : B.normal;
    mixed.uv = glm::mix(A.uv, B.uv, t);
    if (!d_.attributes.empty()) mixed.attrs = mix_attributes(d_.attributes, A.attrs, B.attrs, t, mixed.normal);
    uint32_t c;
    if (!moved && mixed.normal == B.normal && mixed.uv == B.uv && mixed.attrs == B.attrs)
      c = wb;  // b stays exactly as it was: keep its wedge
    else
      c = new_wedge(mixed);
    map[wa] = c;
    if (c != wb) map[wb] = c;
  }
  // Wedges of a or b away from the edge's faces: copied if the vertex moved.
  for (uint32_t v : {a, b})
    for (uint32_t f : vf_[v])
      for (int k = 0; k < 3; ++k) {
        uint32_t wk = fw_[f][k];
        if (fv_[f][k] != v || map.count(wk)) continue;
        if (v == a || moved) map[wk] = new_wedge(wedges_[wk]);
      }

  for (uint32_t f : tmp_faces_) face_alive_[f] = 0;
  for (uint32_t v : {a, b})
    for (uint32_t f : vf_[v]) {
      if (!face_alive_[f]) continue;
      for (int k = 0; k < 3; ++k) {
        if (fv_[f][k] != a && fv_[f][k] != b) continue;
        auto it = map.find(fw_[f][k]);
        fv_[f][k] = b;
        if (it == map.end()) continue;
        ecol.edits.push_back({f, uint32_t(k), fw_[f][k], it->second});
        fw_[f][k] = it->second;
      }
    }

  // Connectivity: b takes a's faces; the removed faces leave every list.
  for (uint32_t f : tmp_faces_)
    for (int k = 0; k < 3; ++k) {
      std::vector<uint32_t>& l = vf_[fv_[f][k]];
      l.erase(std::remove(l.begin(), l.end(), f), l.end());
    }
  {
    std::vector<uint32_t>& la = vf_[a];
    std::vector<uint32_t>& lb = vf_[b];
    la.erase(std::remove_if(la.begin(), la.end(), [&](uint32_t f) { return !face_alive_[f]; }), la.end());
    lb.erase(std::remove_if(lb.begin(), lb.end(), [&](uint32_t f) { return !face_alive_[f]; }), lb.end());
    for (uint32_t f : la)
      if (std::find(lb.begin(), lb.end(), f) == lb.end()) lb.push_back(f);
    la.clear();
  }
  // Parents for geomorphs must be wedges the coarser mesh draws. A replacement no surviving face
  // uses (its pair's faces were all removed, as with flat shading) gives way to a wedge of the
  // new vertex that is drawn; an apex wedge that only a removed face used leaves without moving,
  // and its parent is a drawn wedge of the same vertex. The same primitive's is preferred. Where
  // the vertex keeps no face (a small closed piece collapsed away) the wedge is its own parent:
  // the piece appears without a blend.
  auto drawn_at = [&](uint32_t v, uint32_t like, bool* used) {
    uint32_t sub = ~0u;
    *used = false;
    for (uint32_t g : vf_[v])
      for (int m = 0; m < 3; ++m) {
        if (fv_[g][m] != v) continue;
        const uint32_t w = fw_[g][m];
        *used = *used || w == like;
        if (sub == ~0u || (wedges_[w].primitive == wedges_[like].primitive && wedges_[sub].primitive != wedges_[like].primitive))
          sub = w;
      }
    return sub;
  };
  for (auto& [from, to] : map) {
    bool used;
    uint32_t sub = drawn_at(b, to, &used);
    ecol.parents.emplace_back(from, used ? to : sub != ~0u ? sub : from);
  }
  for (uint32_t f : tmp_faces_)
    for (int k = 0; k < 3; ++k) {
      const uint32_t wo = fw_[f][k];
      if (map.count(wo)) continue;
      const uint32_t o = fv_[f][k] == a ? b : fv_[f][k];  // a's corners now sit on b
      bool used;
      uint32_t sub = drawn_at(o, wo, &used);
      if (!used) ecol.parents.emplace_back(wo, sub != ~0u ? sub : wo);
    }
  std::sort(ecol.parents.begin(), ecol.parents.end());
  ecol.parents.erase(std::unique(ecol.parents.begin(), ecol.parents.end()), ecol.parents.end());

  for (int p = 0; p < P_; ++p) q_[b * P_ + p].add(q_[a * P_ + p]);
  x_[b] = glm::dvec3(xf);
  joints_[b] = j;
  weights_[b] = w;
  for (int p = 0; p < P_; ++p) {
    if (!morph_.empty()) morph_[b * P_ + p] = (1.0 - place.t_attr) * morph_[a * P_ + p] + place.t_attr * morph_[b * P_ + p];
    y_[b * P_ + p] = yc_[p];
  }
  own_form_ready_[b] = 0;
  alive_[a] = 0;
  ++version_[b];
  ++version_[a];
  // Kinds around the new vertex can change (a seam broken, a border shortened): classify again.
  neighbours(b, &tmp_verts_);
  tmp_verts_.push_back(b);
  rekinded_.clear();
  b_rekinded_ = false;
  for (uint32_t v : tmp_verts_) {
    const auto [k, g] = classify_vertex(v);
    if (v == b) b_rekinded_ = k != kind_[v] || g != gkind_[v];
    if (v != b && (k != kind_[v] || g != gkind_[v])) {
      ++version_[v];  // its queued edges were costed under the old kind
      rekinded_.push_back(v);
    }
    kind_[v] = k;
    gkind_[v] = g;
  }
  ecols_.push_back(std::move(ecol));
}

}  // namespace pm::detail
