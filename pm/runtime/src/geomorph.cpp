// Each blending wedge is drawn as mix(drawn attributes of its parent, its own, blend). Parents are
// activated by earlier splits, so evaluating in activation order makes chains of blending wedges
// (a wedge whose parent is itself blending) land exactly on their common ancestor at blend 0.
#include "pm/geomorph.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace pm {

namespace {

// (1 - u) * a + u * b over the union of both joint sets; more than kMaxInfluences joints keep the
// kMaxInfluences largest.
void blend_influences(const JointSet& ja, const WeightSet& wa, const JointSet& jb, const WeightSet& wb, float u,
                      JointSet& jo, WeightSet& wo) {
  std::array<uint16_t, 2 * kMaxInfluences> j{};
  std::array<float, 2 * kMaxInfluences> w{};
  int n = 0;
  auto put = [&](uint16_t joint, float weight) {
    if (weight <= 0.0f) return;
    for (int k = 0; k < n; ++k)
      if (j[k] == joint) {
        w[k] += weight;
        return;
      }
    j[n] = joint;
    w[n++] = weight;
  };
  for (int k = 0; k < kMaxInfluences; ++k) put(ja[k], (1.0f - u) * wa[k]);
  for (int k = 0; k < kMaxInfluences; ++k) put(jb[k], u * wb[k]);
  if (n > kMaxInfluences) {
    std::array<int, 2 * kMaxInfluences> order{};
    for (int k = 0; k < n; ++k) order[k] = k;
    std::partial_sort(order.begin(), order.begin() + kMaxInfluences, order.begin() + n,
                      [&](int a, int b) { return w[a] > w[b]; });
    float sum = 0;
    for (int k = 0; k < kMaxInfluences; ++k) sum += w[order[k]];
    for (int k = 0; k < kMaxInfluences; ++k) {
      jo[k] = j[order[k]];
      wo[k] = w[order[k]] / sum;
    }
    return;
  }
  jo = JointSet{};
  wo = WeightSet{};
  for (int k = 0; k < n; ++k) {
    jo[k] = j[k];
    wo[k] = w[k];
  }
}

// A tangent between a (u = 0) and b (u = 1), as the normal blends, with the nearer end's handedness.
glm::vec4 blend_tangent(const glm::vec4& a, const glm::vec4& b, float u) {
  glm::vec3 t = glm::mix(glm::vec3(a), glm::vec3(b), u);
  float len = glm::length(t);
  if (!(len > 1e-12f)) return b;
  return glm::vec4(t / len, u < 0.5f && a.w != 0.0f ? a.w : b.w);
}

// Wedge w's n values in `to`: mix(from_a[w_a], from_b[w], u) (u = 1: exactly from_b's).
void mix_values(std::vector<float>& to, const std::vector<float>& from_a, uint32_t wa, const std::vector<float>& from_b,
                uint32_t w, int n, float u) {
  for (int c = 0; c < n; ++c) {
    const float a = from_a[std::size_t(wa) * n + c], b = from_b[std::size_t(w) * n + c];
    to[std::size_t(w) * n + c] = u >= 1.0f ? b : u <= 0.0f ? a : a + (b - a) * u;
  }
}

}  // namespace

Geomorph::Geomorph(const ProgressiveMesh& pm, LodState& lod, GeomorphOptions options)
    : pm_(&pm), lod_(&lod), options_(options), target_(lod.level()) {
  const std::size_t W = pm.wedge_count(), n = pm.vsplit_count();
  activation_.assign(W, uint32_t(n));
  std::vector<uint8_t> base(W, 0);
  for (const PmPrimitive& pp : pm.primitives) std::fill_n(base.begin() + pp.wedge_begin, pp.base_wedges, 1);
  // A wedge is activated by the first split that writes it into a corner or a new face.
  auto claim = [&](uint32_t w, std::size_t i) {
    if (!base[w] && activation_[w] == n) activation_[w] = uint32_t(i);
  };
  for (std::size_t i = 0; i < n; ++i) {
    for (uint32_t c = pm.corner_offsets[i]; c < pm.corner_offsets[i + 1]; ++c) claim(pm.corners[c].fine, i);
    for (uint32_t f = 3 * pm.face_offsets[i]; f < 3 * pm.face_offsets[i + 1]; ++f) claim(pm.face_wedges[f], i);
  }
  source_ = pm.parent;
  split_begin_.assign(n + 1, 0);
  for (uint32_t w = 0; w < W; ++w)
    if (activation_[w] < n) ++split_begin_[activation_[w] + 1];
  for (std::size_t i = 0; i < n; ++i) split_begin_[i + 1] += split_begin_[i];
  split_wedges_.resize(split_begin_[n]);
  std::vector<uint32_t> fill(split_begin_.begin(), split_begin_.end() - 1);
  for (uint32_t w = 0; w < W; ++w)
    if (activation_[w] < n) split_wedges_[fill[activation_[w]]++] = w;
  // A non-base wedge without a parent (some streams have a few: a seam wedge that appears beside
  // a split) blends from what a sibling at the same position blends from, else from the split's
  // nearest retired wedge; with neither it does not blend.
  for (std::size_t i = 0; i < n; ++i)
    for (uint32_t k = split_begin_[i]; k < split_begin_[i + 1]; ++k) {
      const uint32_t w = split_wedges_[k];
      if (source_[w] != kNoParent) continue;
      for (uint32_t k2 = split_begin_[i]; k2 < split_begin_[i + 1] && source_[w] == kNoParent; ++k2) {
        uint32_t v = split_wedges_[k2];
        if (pm.parent[v] != kNoParent && pm.positions[v] == pm.positions[w]) source_[w] = pm.parent[v];
      }
      if (source_[w] != kNoParent) continue;
      float best = std::numeric_limits<float>::infinity();
      for (uint32_t c = pm.corner_offsets[i]; c < pm.corner_offsets[i + 1]; ++c) {
        uint32_t v = pm.corners[c].coarse;
        float d = glm::length(pm.positions[v] - pm.positions[w]);
        if (d < best) best = d, source_[w] = v;
      }
    }

  blend_.assign(W, 1.0f);
  dir_.assign(W, 0);
  listed_.assign(W, 0);
  positions_ = pm.positions;
  normals_ = pm.normals;
  own_tangents_ = wedge_tangents(pm);
  tangents_ = own_tangents_;
  joints_ = pm.joints;
  weights_ = pm.weights;
  for (std::size_t k = 0; k < pm.attributes.size(); ++k)
    if (pm.attributes[k].kind == AttributeKind::kMorph) {
      morph_deltas_.push_back(pm.attributes[k]);
      morph_source_.push_back(k);
    }
  dirty_ = {0, W};
}

void Geomorph::touch(uint32_t w) {
  if (dirty_.begin == dirty_.end) {
    dirty_ = {w, std::size_t(w) + 1};
  } else {
    dirty_.begin = std::min<std::size_t>(dirty_.begin, w);
    dirty_.end = std::max<std::size_t>(dirty_.end, std::size_t(w) + 1);
  }
}

void Geomorph::add(uint32_t w, float blend, int8_t dir) {
  blend_[w] = blend;
  dir_[w] = dir;
  if (!listed_[w]) {
    listed_[w] = 1;
    morphing_.push_back(w);
    order_dirty_ = true;
  }
}

void Geomorph::reset(uint32_t w) {
  blend_[w] = 1.0f;
  dir_[w] = 0;
  listed_[w] = 0;
  positions_[w] = pm_->positions[w];
  if (!normals_.empty()) normals_[w] = pm_->normals[w];
  if (!tangents_.empty()) tangents_[w] = own_tangents_[w];
  if (!joints_.empty()) {
    joints_[w] = pm_->joints[w];
    weights_[w] = pm_->weights[w];
  }
  for (std::size_t k = 0; k < morph_deltas_.size(); ++k) {
    const VertexAttribute& own = pm_->attributes[morph_source_[k]];
    const std::size_t n = std::size_t(own.components);
    std::copy_n(own.values.begin() + w * n, n, morph_deltas_[k].values.begin() + w * n);
  }
  touch(w);
}

void Geomorph::set_target(std::size_t level) {
  level = std::min(level, pm_->vsplit_count());
  const std::size_t L = lod_->level();
  // Splits to undo head for their parents (those already blending keep their blend).
  for (std::size_t i = level; i < L; ++i)
    for (uint32_t k = split_begin_[i]; k < split_begin_[i + 1]; ++k) {
      uint32_t w = split_wedges_[k];
      add(w, listed_[w] ? blend_[w] : 1.0f, -1);
    }
  // Pending collapses no longer wanted turn around.
  for (std::size_t i = target_; i < std::min(level, L); ++i)
    for (uint32_t k = split_begin_[i]; k < split_begin_[i + 1]; ++k) {
      uint32_t w = split_wedges_[k];
      if (listed_[w]) dir_[w] = +1;
    }
  if (level > L) {
    lod_->refine(level - L);
    for (std::size_t i = L; i < level; ++i)
      for (uint32_t k = split_begin_[i]; k < split_begin_[i + 1]; ++k) add(split_wedges_[k], 0.0f, +1);
  }
  target_ = level;
  if (options_.duration <= 0.0f) finish();
  else evaluate();
}

void Geomorph::update(float dt) {
  const float step = options_.duration <= 0.0f ? std::numeric_limits<float>::infinity() : dt / options_.duration;
  for (uint32_t w : morphing_) {
    if (dir_[w] > 0) blend_[w] = std::min(1.0f, blend_[w] + step);
    else if (dir_[w] < 0) blend_[w] = std::max(0.0f, blend_[w] - step);
  }
  // Collapses whose retired wedges have all reached their parents, finest first.
  while (lod_->level() > target_) {
    std::size_t i = lod_->level() - 1;
    bool arrived = true;
    for (uint32_t k = split_begin_[i]; k < split_begin_[i + 1] && arrived; ++k)
      arrived = dir_[split_wedges_[k]] < 0 && blend_[split_wedges_[k]] <= 0.0f;
    if (!arrived) break;
    lod_->coarsen(1);
    for (uint32_t k = split_begin_[i]; k < split_begin_[i + 1]; ++k) reset(split_wedges_[k]);
  }
  for (uint32_t w : morphing_)
    if (listed_[w] && dir_[w] > 0 && blend_[w] >= 1.0f) reset(w);
  std::erase_if(morphing_, [&](uint32_t w) { return !listed_[w]; });
  evaluate();
}

void Geomorph::finish() { update(std::numeric_limits<float>::infinity()); }

void Geomorph::set_blend(std::size_t from, std::size_t to, float u) {
  assert(from <= to && to <= lod_->level());
  for (std::size_t i = from; i < to; ++i)
    for (uint32_t k = split_begin_[i]; k < split_begin_[i + 1]; ++k) add(split_wedges_[k], std::clamp(u, 0.0f, 1.0f), 0);
  evaluate();
}

void Geomorph::evaluate() {
  if (order_dirty_) {
    std::sort(morphing_.begin(), morphing_.end(), [&](uint32_t a, uint32_t b) {
      return activation_[a] != activation_[b] ? activation_[a] < activation_[b] : a < b;
    });
    order_dirty_ = false;
  }
  const ProgressiveMesh& pm = *pm_;
  for (uint32_t w : morphing_) {
    const uint32_t p = source_[w];
    if (p == kNoParent) continue;
    const float u = blend_[w];
    for (std::size_t k = 0; k < morph_deltas_.size(); ++k) {
      std::vector<float>& drawn = morph_deltas_[k].values;
      mix_values(drawn, drawn, p, pm.attributes[morph_source_[k]].values, w, morph_deltas_[k].components, u);
    }
    if (u >= 1.0f) {  // exactly the own attributes, not p + (w - p)
      positions_[w] = pm.positions[w];
      if (!normals_.empty()) normals_[w] = pm.normals[w];
      if (!tangents_.empty()) tangents_[w] = own_tangents_[w];
      if (!joints_.empty()) joints_[w] = pm.joints[w], weights_[w] = pm.weights[w];
      touch(w);
      continue;
    }
    if (u <= 0.0f) {  // exactly the parent's (a unit normal renormalised can move by an ulp)
      positions_[w] = positions_[p];
      if (!normals_.empty()) normals_[w] = normals_[p];
      if (!tangents_.empty()) tangents_[w] = tangents_[p];
      if (!joints_.empty()) joints_[w] = joints_[p], weights_[w] = weights_[p];
      touch(w);
      continue;
    }
    positions_[w] = glm::mix(positions_[p], pm.positions[w], u);
    if (!normals_.empty()) {
      glm::vec3 nrm = glm::mix(normals_[p], pm.normals[w], u);
      float len = glm::length(nrm);
      normals_[w] = len > 1e-12f ? nrm / len : pm.normals[w];
    }
    if (!tangents_.empty()) tangents_[w] = blend_tangent(tangents_[p], own_tangents_[w], u);
    if (!joints_.empty()) blend_influences(joints_[p], weights_[p], pm.joints[w], pm.weights[w], u, joints_[w], weights_[w]);
    touch(w);
  }
}

}  // namespace pm
