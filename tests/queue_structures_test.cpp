// The collapse queue's containers against the standard library's over long random sequences of
// operations: the same least entry and the same look-ups (the builder's output depends on both).
#include <gtest/gtest.h>

#include <iterator>
#include <set>
#include <vector>
#include <random>
#include <unordered_map>

#include "../pm/builder/src/collapse/queue_structures.h"

namespace {

struct Entry {
  double cost;
  uint32_t candidate;  // the heap's index: one entry per slot
  uint64_t order;      // unique: the order is total
  bool operator<(const Entry& o) const { return cost != o.cost ? cost > o.cost : order < o.order; }
};

// Against a std::set of the live entries: pushes, in-place updates (up and down) and removals
// anywhere, with few distinct costs so that ties go to the order field.
TEST(QueueStructures, QuadHeapKeepsTheLeastEntryThroughUpdatesAndRemovals) {
  std::mt19937 rng(7);
  pm::detail::QuadHeap<Entry> heap;
  auto pops_first = [](const Entry& x, const Entry& y) { return y < x; };
  std::set<Entry, decltype(pops_first)> live(pops_first);
  std::vector<Entry> by_slot(2000);
  std::vector<uint32_t> free_slots;
  for (uint32_t s = 0; s < by_slot.size(); ++s) free_slots.push_back(s);
  uint64_t order = 0;
  std::size_t pops = 0, updates = 0, removals = 0;
  for (int step = 0; step < 300000; ++step) {
    const unsigned op = rng() % 8;
    if (op < 3 && !free_slots.empty()) {  // push into a free slot
      const uint32_t s = free_slots.back();
      free_slots.pop_back();
      by_slot[s] = {double(rng() % 50), s, order++};
      heap.push(by_slot[s]);
      live.insert(by_slot[s]);
    } else if (op < 5 && !live.empty()) {  // update a random live slot
      const uint32_t s = std::next(live.begin(), rng() % live.size())->candidate;
      live.erase(by_slot[s]);
      by_slot[s] = {double(rng() % 50), s, order++};
      heap.update(by_slot[s]);
      live.insert(by_slot[s]);
      ++updates;
    } else if (op < 6 && !live.empty()) {  // remove a random live slot
      const uint32_t s = std::next(live.begin(), rng() % live.size())->candidate;
      live.erase(by_slot[s]);
      heap.remove(s);
      free_slots.push_back(s);
      ASSERT_FALSE(heap.contains(s));
      ++removals;
    } else if (!live.empty()) {  // pop
      ASSERT_EQ(heap.top().order, live.begin()->order) << "step " << step;
      const uint32_t s = heap.top().candidate;
      heap.pop();
      live.erase(live.begin());
      free_slots.push_back(s);
      ++pops;
    }
    ASSERT_EQ(heap.size(), live.size());
    if (!live.empty()) {
      ASSERT_EQ(heap.top().order, live.begin()->order) << "step " << step;
    }
  }
  EXPECT_GT(pops, 20000u);
  EXPECT_GT(updates, 20000u);
  EXPECT_GT(removals, 20000u);
}

TEST(QueueStructures, EdgeMapMatchesUnorderedMap) {
  std::mt19937_64 rng(11);
  pm::detail::EdgeMap<double> costs;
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
        const auto it = reference.find(k);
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
