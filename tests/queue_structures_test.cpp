// The collapse queue's containers against the standard library's: the same pops and look-ups
// over long random sequences of operations (the builder's output depends on both being exact).
#include <gtest/gtest.h>

#include <queue>
#include <random>
#include <unordered_map>

#include "../pm/builder/src/collapse/queue_structures.h"

namespace {

struct Entry {
  double cost;
  uint64_t order;  // unique: the order is total
  bool operator<(const Entry& o) const { return cost != o.cost ? cost > o.cost : order < o.order; }
};

TEST(QueueStructures, QuadHeapPopsWhatPriorityQueuePops) {
  std::mt19937 rng(7);
  pm::detail::QuadHeap<Entry> heap;
  std::priority_queue<Entry> reference;
  uint64_t order = 0;
  std::size_t pops = 0;
  for (int step = 0; step < 200000; ++step) {
    if (rng() % 3 != 0 || reference.empty()) {
      // Few distinct costs, so ties are decided by the order field.
      const Entry e{double(rng() % 50), order++};
      heap.push(e);
      reference.push(e);
    } else {
      ASSERT_EQ(heap.top().order, reference.top().order) << "step " << step;
      heap.pop();
      reference.pop();
      ++pops;
    }
    ASSERT_EQ(heap.size(), reference.size());
  }
  for (; !reference.empty(); reference.pop(), heap.pop()) ASSERT_EQ(heap.top().order, reference.top().order);
  EXPECT_TRUE(heap.empty());
  EXPECT_GT(pops, 50000u);
}

TEST(QueueStructures, EdgeCostsMatchUnorderedMap) {
  std::mt19937_64 rng(11);
  pm::detail::EdgeCosts costs;
  std::unordered_map<uint64_t, double> reference;
  // Keys from a small range so that sets, overwrites and erases hit the same runs again and again.
  auto key = [&] { return 1 + rng() % 5000; };
  for (int step = 0; step < 300000; ++step) {
    const uint64_t k = key();
    switch (rng() % 4) {
      case 0:
      case 1: {
        const double c = double(rng() % 1000);
        costs.set(k, c);
        reference[k] = c;
        break;
      }
      case 2:
        costs.erase(k);
        reference.erase(k);
        break;
      default: {
        const double* c = costs.find(k);
        auto it = reference.find(k);
        ASSERT_EQ(c != nullptr, it != reference.end()) << "step " << step << " key " << k;
        if (c) {
          ASSERT_EQ(*c, it->second);
        }
      }
    }
    ASSERT_EQ(costs.size(), reference.size());
  }
  for (uint64_t k = 1; k <= 5000; ++k) {
    const double* c = costs.find(k);
    ASSERT_EQ(c != nullptr, reference.count(k) == 1) << k;
  }
  costs.clear();
  EXPECT_EQ(costs.size(), 0u);
  for (const auto& [k, c] : reference) EXPECT_EQ(costs.find(k), nullptr);
}

}  // namespace
