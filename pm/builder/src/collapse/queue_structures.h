// The collapse queue's two containers (CollapseQueue in simplifier.h): its heap and its per-edge
// costs. With ~10^5 entries, std::priority_queue's binary levels and std::unordered_map's
// node per entry cost the collapse loop more than the work between them (docs/performance.md).
#pragma once
#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace pm::detail {

// A 4-ary min-heap on T's operator< read as "pops later" (std::priority_queue's convention): half
// the levels of a binary heap, and a node's four children share cache lines. With a total order
// it pops exactly what any heap pops.
template <class T>
class QuadHeap {
 public:
  bool empty() const { return v_.empty(); }
  std::size_t size() const { return v_.size(); }
  const T& top() const { return v_.front(); }
  void clear() { v_.clear(); }

  void push(const T& e) {
    std::size_t i = v_.size();
    v_.push_back(e);
    while (i > 0) {
      const std::size_t parent = (i - 1) / 4;
      if (!first(e, v_[parent])) break;
      v_[i] = v_[parent];
      i = parent;
    }
    v_[i] = e;
  }

  void pop() {
    const T last = v_.back();
    v_.pop_back();
    const std::size_t n = v_.size();
    if (n == 0) return;
    std::size_t i = 0;
    for (;;) {
      const std::size_t c = 4 * i + 1;
      if (c >= n) break;
      std::size_t best = c;
      for (std::size_t k = c + 1; k < std::min(c + 4, n); ++k)
        if (first(v_[k], v_[best])) best = k;
      if (!first(v_[best], last)) break;
      v_[i] = v_[best];
      i = best;
    }
    v_[i] = last;
  }

 private:
  static bool first(const T& x, const T& y) { return y < x; }  // x pops before y
  std::vector<T> v_;
};

// Per edge key (never 0), a cost: open addressing with linear probing, at most half full; an
// erase shifts the rest of its run back, so no tombstones pile up over a build.
class EdgeCosts {
 public:
  const double* find(uint64_t key) const {
    if (keys_.empty()) return nullptr;
    for (std::size_t i = home(key);; i = (i + 1) & mask()) {
      if (keys_[i] == key) return &costs_[i];
      if (keys_[i] == 0) return nullptr;
    }
  }

  void set(uint64_t key, double cost) {
    if (2 * (count_ + 1) > keys_.size()) grow();
    std::size_t i = home(key);
    while (keys_[i] != 0 && keys_[i] != key) i = (i + 1) & mask();
    count_ += keys_[i] == 0;
    keys_[i] = key;
    costs_[i] = cost;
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
        costs_[i] = costs_[j];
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

  std::size_t size() const { return count_; }

 private:
  std::size_t mask() const { return keys_.size() - 1; }
  std::size_t home(uint64_t key) const { return std::size_t((key * 0x9E3779B97F4A7C15ull) >> shift_); }

  void grow() {  // twice the slots, every entry placed again
    std::vector<uint64_t> keys = std::move(keys_);
    std::vector<double> costs = std::move(costs_);
    const std::size_t n = std::max<std::size_t>(64, 2 * keys.size());
    keys_.assign(n, 0);
    costs_.assign(n, 0.0);
    shift_ = 64 - std::countr_zero(n);
    count_ = 0;
    for (std::size_t i = 0; i < keys.size(); ++i)
      if (keys[i] != 0) set(keys[i], costs[i]);
  }

  std::vector<uint64_t> keys_;  // 0: empty
  std::vector<double> costs_;
  std::size_t count_ = 0;
  int shift_ = 64;
};

}  // namespace pm::detail
