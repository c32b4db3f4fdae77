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
  void allocate(std::size_t vertices, int poses) { allocate(std::vector<uint8_t>(vertices, 1), poses); }

  // Zeroed entries for each vertex v with stored[v], in vertex order; the others have none until
  // acquire().
  void allocate(const std::vector<uint8_t>& stored, int poses) {
    P = poses;
    slot_.assign(stored.size(), kReleased);
    owner_.assign(stored.size(), kReleased);
    used_ = 0;
    for (std::size_t v = 0; v < stored.size(); ++v)
      if (stored[v]) {
        slot_[v] = used_;
        owner_[used_++] = uint32_t(v);
      }
    qs_.clear();
    ys_.clear();
    while (qs_.size() * kChunkVertices < used_) add_chunk();
  }

  // Zeroed entries for v, which has none: the slot after the last.
  void acquire(uint32_t v) {
    if (used_ == qs_.size() * kChunkVertices) add_chunk();
    slot_[v] = used_;
    owner_[used_] = v;
    std::memset(static_cast<void*>(in(qs_, used_)), 0, std::size_t(P) * sizeof(Q));
    std::memset(static_cast<void*>(in(ys_, used_)), 0, std::size_t(P) * sizeof(Y));
    ++used_;
  }

  Q* q(uint32_t v) { return in(qs_, slot_[v]); }
  const Q* q(uint32_t v) const { return in(qs_, slot_[v]); }
  Y* y(uint32_t v) { return in(ys_, slot_[v]); }
  const Y* y(uint32_t v) const { return in(ys_, slot_[v]); }
  bool stored(uint32_t v) const { return slot_[v] != kReleased; }

  // v's entries are given up (v is gone, or no longer needs them): the last slot's vertex moves
  // into v's slot, and a chunk left empty is freed. Nothing to do for a vertex without entries.
  void release(uint32_t v) {
    if (!stored(v)) return;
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
  void add_chunk() {
    qs_.push_back(std::make_unique<Q[]>(kChunkVertices * std::size_t(P)));
    ys_.push_back(std::make_unique<Y[]>(kChunkVertices * std::size_t(P)));
  }

  template <class T>
  T* in(const std::vector<std::unique_ptr<T[]>>& chunks, uint32_t slot) const {
    return chunks[slot >> kChunkShift].get() + (slot & (kChunkVertices - 1)) * std::size_t(P);
  }

  std::vector<uint32_t> slot_;   // per vertex, its slot (kReleased: none)
  std::vector<uint32_t> owner_;  // per slot, its vertex
  uint32_t used_ = 0;            // slots [0, used_) hold live vertices
  std::vector<std::unique_ptr<Q[]>> qs_;
  std::vector<std::unique_ptr<Y[]>> ys_;
};

}  // namespace pm::detail
