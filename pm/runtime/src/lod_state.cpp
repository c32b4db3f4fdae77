// The cursor: applying a split writes its corner changes and appends its faces; a collapse
// undoes exactly that. Both cost O(corners touched).
#include "pm/lod_state.h"

#include <algorithm>

namespace pm {

LodState::LodState(const ProgressiveMesh& pm) : pm_(&pm) {
  indices_.assign(3 * pm.face_count(), 0);
  active_.resize(pm.primitives.size());
  std::size_t base = 0;
  for (std::size_t p = 0; p < pm.primitives.size(); ++p) {
    const PmPrimitive& pp = pm.primitives[p];
    std::copy_n(pm.base_indices.begin() + 3 * base, 3 * pp.base_faces, indices_.begin() + 3 * pp.face_begin);
    active_[p] = pp.base_faces;
    base += pp.base_faces;
  }
  face_primitive_.resize(pm.face_wedges.size() / 3);
  for (std::size_t f = 0; f < face_primitive_.size(); ++f)
    face_primitive_[f] = uint16_t(pm.primitive_of_wedge(pm.face_wedges[3 * f]));
  dirty_ = {0, indices_.size()};
}

void LodState::touch(std::size_t index) {
  if (dirty_.begin == dirty_.end) {
    dirty_ = {index, index + 1};
  } else {
    dirty_.begin = std::min(dirty_.begin, index);
    dirty_.end = std::max(dirty_.end, index + 1);
  }
}

std::size_t LodState::refine(std::size_t n) {
  std::size_t done = 0;
  for (; done < n && level_ < pm_->vsplit_count(); ++done, ++level_) {
    for (uint32_t c = pm_->corner_offsets[level_]; c < pm_->corner_offsets[level_ + 1]; ++c) {
      const CornerChange& ch = pm_->corners[c];
      indices_[ch.corner] = ch.fine;
      touch(ch.corner);
    }
    for (uint32_t f = pm_->face_offsets[level_]; f < pm_->face_offsets[level_ + 1]; ++f) {
      uint16_t p = face_primitive_[f];
      std::size_t slot = pm_->primitives[p].face_begin + active_[p]++;
      for (int k = 0; k < 3; ++k) indices_[3 * slot + k] = pm_->face_wedges[3 * f + k];
      touch(3 * slot);
      touch(3 * slot + 2);
    }
  }
  return done;
}

std::size_t LodState::coarsen(std::size_t n) {
  std::size_t done = 0;
  for (; done < n && level_ > 0; ++done) {
    --level_;
    // Faces leave in the reverse order they came in, so each is its primitive's last slot.
    for (uint32_t f = pm_->face_offsets[level_ + 1]; f-- > pm_->face_offsets[level_];) --active_[face_primitive_[f]];
    for (uint32_t c = pm_->corner_offsets[level_ + 1]; c-- > pm_->corner_offsets[level_];) {
      const CornerChange& ch = pm_->corners[c];
      indices_[ch.corner] = ch.coarse;
      touch(ch.corner);
    }
  }
  return done;
}

void LodState::set_level(std::size_t level) {
  level = std::min(level, pm_->vsplit_count());
  if (level > level_)
    refine(level - level_);
  else
    coarsen(level_ - level);
}

std::size_t LodState::triangle_count() const {
  std::size_t n = 0;
  for (uint32_t a : active_) n += a;
  return n;
}

}  // namespace pm
