// Per-vertex, per-pose arrays that shrink as the mesh does: PoseQuadrics (simplifier.h) keeps its
// quadrics and posed positions here, most of a build's memory. A build collapses nearly every
// vertex, so a vertex that dies hands its slot to the last slot's vertex, and every chunk past
// the last slot in use is freed: the arrays follow the live vertex count instead of holding the
// input's size to the end.
#pragma once
#include <cstdint>
#include <cstring>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <memory>
#include <type_traits>
#include <vector>

namespace pm::detail {

// Each vertex's P entries of Q and of Y lie side by side (slot * P + p within a chunk).
template <class Q, class Y>
class PoseStore {
 public:
  static constexpr uint32_t kChunkShift = 10;  // 1024 vertices: 1 MB of quadrics at 24 poses
  static constexpr uint32_t kChunkVertices = 1u << kChunkShift;
  static constexpr uint32_t kReleased = ~0u;
  static_assert(std::is_trivially_copyable_v<Q> && std::is_trivially_copyable_v<Y>);

  int P = 0;  // entries per vertex (the training poses), set by allocate

  // Zeroed entries for every vertex, slot v for vertex v.
  void allocate(std::size_t vertices, int poses) {
    P = poses;
    slot_.resize(vertices);
    owner_.resize(vertices);
    for (std::size_t v = 0; v < vertices; ++v) slot_[v] = owner_[v] = uint32_t(v);
    used_ = uint32_t(vertices);
    const std::size_t chunks = (vertices + kChunkVertices - 1) / kChunkVertices;
    qs_.clear();
    ys_.clear();
    for (std::size_t c = 0; c < chunks; ++c) {
      qs_.push_back(std::make_unique<Q[]>(kChunkVertices * std::size_t(P)));
      ys_.push_back(std::make_unique<Y[]>(kChunkVertices * std::size_t(P)));
    }
  }

  Q* q(uint32_t v) { return in(qs_, slot_[v]); }
  const Q* q(uint32_t v) const { return in(qs_, slot_[v]); }
  Y* y(uint32_t v) { return in(ys_, slot_[v]); }
  const Y* y(uint32_t v) const { return in(ys_, slot_[v]); }
  bool live(uint32_t v) const { return slot_[v] != kReleased; }

  // v is gone for good: the last slot's vertex moves into v's slot, and a chunk left empty is freed.
  void release(uint32_t v) {
    const uint32_t s = slot_[v], last = used_ - 1, moved = owner_[last];
    if (s != last) {
      std::memcpy(in(qs_, s), in(qs_, last), std::size_t(P) * sizeof(Q));
      std::memcpy(in(ys_, s), in(ys_, last), std::size_t(P) * sizeof(Y));
      slot_[moved] = s;
      owner_[s] = moved;
    }
    slot_[v] = kReleased;
    used_ = last;
    if (qs_.size() > (used_ + kChunkVertices - 1) / kChunkVertices) {
      qs_.pop_back();
      ys_.pop_back();
#if defined(__GLIBC__)
      malloc_trim(0);  // glibc keeps freed chunks mapped for the next allocations; the peak is what counts
#endif
    }
  }

  std::size_t live_count() const { return used_; }
  std::size_t chunk_count() const { return qs_.size(); }

 private:
  template <class T>
  T* in(const std::vector<std::unique_ptr<T[]>>& chunks, uint32_t slot) const {
    return chunks[slot >> kChunkShift].get() + (slot & (kChunkVertices - 1)) * std::size_t(P);
  }

  std::vector<uint32_t> slot_;   // per vertex, its slot (kReleased once gone)
  std::vector<uint32_t> owner_;  // per slot, its vertex
  uint32_t used_ = 0;            // slots [0, used_) hold live vertices
  std::vector<std::unique_ptr<Q[]>> qs_;
  std::vector<std::unique_ptr<Y[]>> ys_;
};

}  // namespace pm::detail
