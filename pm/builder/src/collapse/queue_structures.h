// The collapse queue's two containers (CollapseQueue in simplifier.h): its heap and its per-edge
// table. With ~10^5 entries, std::priority_queue's binary levels and std::unordered_map's
// node per entry cost the collapse loop more than the work between them (docs/performance.md).
#pragma once
#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pm::detail {

// A 4-ary min-heap on T's operator< read as "pops later" (std::priority_queue's convention),
// indexed by each entry's slot (T::candidate, below slots()): an entry can be changed or taken
// out where it is, so a re-costed edge replaces its old entry instead of leaving it to be popped
// as garbage. Four children share cache lines and there are half the levels of a binary heap.
// With a total order it pops exactly what any heap pops.
template <class T>
class QuadHeap {
 public:
  static constexpr uint32_t kAbsent = ~0u;
  bool empty() const { return v_.empty(); }
  std::size_t size() const { return v_.size(); }
  const T& top() const { return v_.front(); }
  bool contains(uint32_t slot) const { return slot < at_.size() && at_[slot] != kAbsent; }
  void reserve(std::size_t n) {
    v_.reserve(n);
    at_.reserve(n);
  }
  void clear() {
    v_.clear();
    at_.clear();
  }

  void push(const T& e) {  // e.candidate must not be in the heap
    if (e.candidate >= at_.size()) at_.resize(e.candidate + 1, kAbsent);
    v_.push_back(e);
    up(v_.size() - 1, e);
  }

  void update(const T& e) {  // e.candidate's entry becomes e
    const std::size_t i = at_[e.candidate];
    if (i > 0 && first(e, v_[(i - 1) / 4])) up(i, e);
    else down(i, e);
  }

  void remove(uint32_t slot) {
    const std::size_t i = at_[slot];
    at_[slot] = kAbsent;
    const T last = v_.back();
    v_.pop_back();
    if (i == v_.size()) return;
    if (i > 0 && first(last, v_[(i - 1) / 4])) up(i, last);
    else down(i, last);
  }

  void pop() { remove(v_.front().candidate); }

 private:
  static bool first(const T& x, const T& y) { return y < x; }  // x pops before y
  void put(std::size_t i, const T& e) {
    v_[i] = e;
    at_[e.candidate] = uint32_t(i);
  }
  void up(std::size_t i, const T& e) {  // e into hole i, moved towards the root
    while (i > 0) {
      const std::size_t parent = (i - 1) / 4;
      if (!first(e, v_[parent])) break;
      put(i, v_[parent]);
      i = parent;
    }
    put(i, e);
  }
  void down(std::size_t i, const T& e) {  // e into hole i, moved towards the leaves
    const std::size_t n = v_.size();
    for (;;) {
      const std::size_t c = 4 * i + 1;
      if (c >= n) break;
      std::size_t best = c;
      for (std::size_t k = c + 1; k < std::min(c + 4, n); ++k)
        if (first(v_[k], v_[best])) best = k;
      if (!first(v_[best], e)) break;
      put(i, v_[best]);
      i = best;
    }
    put(i, e);
  }
  std::vector<T> v_;
  std::vector<uint32_t> at_;  // per slot, its index in v_
};

// Per edge key (never 0), a value: open addressing with linear probing, at most 3/4 full; an
// erase shifts the rest of its run back, so no tombstones pile up over a build.
template <class V>
class EdgeMap {
 public:
  V* find(uint64_t key) {
    if (keys_.empty()) return nullptr;
    for (std::size_t i = home(key);; i = (i + 1) & mask()) {
      if (keys_[i] == key) return &values_[i];
      if (keys_[i] == 0) return nullptr;
    }
  }

  void set(uint64_t key, const V& value) {
    if (4 * (count_ + 1) > 3 * keys_.size()) grow();
    std::size_t i = home(key);
    while (keys_[i] != 0 && keys_[i] != key) i = (i + 1) & mask();
    count_ += keys_[i] == 0;
    keys_[i] = key;
    values_[i] = value;
  }

  void erase(uint64_t key) {
    if (keys_.empty()) return;
    std::size_t i = home(key);
    while (keys_[i] != key) {
      if (keys_[i] == 0) return;
      i = (i + 1) & mask();
    }
    // Each later entry of the run whose home is not between the hole and it moves into the
    // hole, so every entry stays reachable from its home.
    for (std::size_t j = (i + 1) & mask(); keys_[j] != 0; j = (j + 1) & mask()) {
      if (((j - home(keys_[j])) & mask()) >= ((j - i) & mask())) {
        keys_[i] = keys_[j];
        values_[i] = values_[j];
        i = j;
      }
    }
    keys_[i] = 0;
    --count_;
  }

  void clear() {
    std::fill(keys_.begin(), keys_.end(), 0);
    count_ = 0;
  }

  void reserve(std::size_t n) {  // room for n keys without growing
    while (4 * n > 3 * keys_.size()) grow();
  }

  std::size_t size() const { return count_; }

 private:
  std::size_t mask() const { return keys_.size() - 1; }
  std::size_t home(uint64_t key) const { return std::size_t((key * 0x9E3779B97F4A7C15ull) >> shift_); }

  void grow() {  // twice the slots, every entry placed again
    std::vector<uint64_t> keys = std::move(keys_);
    std::vector<V> values = std::move(values_);
    const std::size_t n = std::max<std::size_t>(64, 2 * keys.size());
    keys_.assign(n, 0);
    values_.assign(n, V{});
    shift_ = 64 - std::countr_zero(n);
    count_ = 0;
    for (std::size_t i = 0; i < keys.size(); ++i)
      if (keys[i] != 0) set(keys[i], values[i]);
  }

  std::vector<uint64_t> keys_;  // 0: empty
  std::vector<V> values_;
  std::size_t count_ = 0;
  int shift_ = 64;
};

}  // namespace pm::detail
