// A cursor over a ProgressiveMesh: the active level and a live index buffer.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pm/progressive_mesh.h"

namespace pm {

class LodState {
 public:
  // Starts at level 0 (the base mesh). `pm` must have passed validate() and outlive this.
  explicit LodState(const ProgressiveMesh& pm);

  std::size_t level() const { return level_; }   // splits applied, 0 .. vsplit_count()
  std::size_t max_level() const { return pm_->vsplit_count(); }

  // Apply up to n splits / collapses; return how many were applied. O(corners touched).
  std::size_t refine(std::size_t n);
  std::size_t coarsen(std::size_t n);
  void set_level(std::size_t level);

  // Index buffer of face_count() slots (global wedge ids). Primitive p draws
  // indices()[3*face_begin .. 3*(face_begin + active_faces(p))).
  const std::vector<uint32_t>& indices() const { return indices_; }
  uint32_t active_faces(std::size_t primitive) const { return active_[primitive]; }
  std::size_t triangle_count() const;

  // Range of indices() written since clear_dirty() (begin == end when clean).
  struct Range {
    std::size_t begin = 0, end = 0;
  };
  Range dirty() const { return dirty_; }
  void clear_dirty() { dirty_ = Range{}; }

 private:
  void touch(std::size_t index);
  const ProgressiveMesh* pm_;
  std::size_t level_ = 0;
  std::vector<uint32_t> indices_;
  std::vector<uint32_t> active_;           // live faces per primitive
  std::vector<uint16_t> face_primitive_;   // primitive of each split face (face_wedges / 3)
  Range dirty_;
};

}  // namespace pm
