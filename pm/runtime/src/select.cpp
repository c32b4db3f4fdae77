// Binary searches over the non-increasing error list; hysteresis is a clamp between two of them.
#include "pm/select.h"

#include "pm/split_order.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace pm {

float projected_error(float err, float distance, const SelectOptions& o) {
  assert(o.viewport_height > 0 && o.fovy > 0 && o.fovy < 3.14159265f);
  float d = std::max(distance, 1e-6f);
  return err * o.viewport_height / (2.0f * d * std::tan(0.5f * o.fovy));
}

namespace {
// Smallest level whose omitted error projects at or under `budget` pixels.
std::size_t level_under(const std::vector<float>& errors, float distance, const SelectOptions& o, float budget) {
  // err * scale <= budget  <=>  err <= budget / scale; the errors over it form a prefix.
  const float limit = budget / projected_error(1.0f, distance, o);
  auto it = std::partition_point(errors.begin(), errors.end(), [&](float e) { return e > limit; });
  return std::size_t(it - errors.begin());
}

std::size_t level_near(const std::vector<float>& errors, float distance, const SelectOptions& o, std::size_t current) {
  assert(o.tau_px > 0 && o.coarsen_ratio > 0 && o.coarsen_ratio <= 1);
  std::size_t lo = level_under(errors, distance, o, o.tau_px);
  std::size_t hi = level_under(errors, distance, o, o.coarsen_ratio * o.tau_px);
  return std::clamp(std::min(current, errors.size()), lo, hi);
}
}  // namespace

std::size_t select_level(const ProgressiveMesh& pm, float distance, const SelectOptions& o) {
  assert(o.tau_px > 0);
  return level_under(pm.errors, distance, o, o.tau_px);
}

std::size_t select_level(const ProgressiveMesh& pm, float distance, const SelectOptions& o, std::size_t current) {
  return level_near(pm.errors, distance, o, current);
}

std::size_t select_level(const SplitOrder& order, float distance, const SelectOptions& o) {
  assert(o.tau_px > 0);
  return level_under(order.errors(), distance, o, o.tau_px);
}

std::size_t select_level(const SplitOrder& order, float distance, const SelectOptions& o, std::size_t current) {
  return level_near(order.errors(), distance, o, current);
}

std::size_t level_for_triangles(const ProgressiveMesh& pm, std::size_t triangles) {
  const std::size_t base = pm.base_face_count();
  if (triangles < base) return 0;
  // face_offsets[l] faces are added by the first l splits; non-decreasing.
  auto it = std::upper_bound(pm.face_offsets.begin(), pm.face_offsets.end(), uint32_t(std::min<std::size_t>(triangles - base, 0xffffffffu)));
  std::size_t l = std::size_t(it - pm.face_offsets.begin());
  return l == 0 ? 0 : std::min(l - 1, pm.vsplit_count());
}

}  // namespace pm
