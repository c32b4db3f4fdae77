// The builder's per-vertex, per-pose store: every live vertex keeps its entries while others are
// released in random order, and the chunks follow the live count down.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include "../pm/builder/src/collapse/pose_store.h"

namespace {

struct Value {
  uint32_t vertex, pose;
};

TEST(PoseStore, LiveVerticesKeepTheirEntriesAndEmptyChunksAreFreed) {
  using Store = pm::detail::PoseStore<Value, float>;
  const uint32_t V = 5 * Store::kChunkVertices + 17;
  const int P = 3;
  Store store;
  store.allocate(V, P);
  ASSERT_EQ(store.chunk_count(), 6u);
  for (uint32_t v = 0; v < V; ++v)
    for (int p = 0; p < P; ++p) {
      EXPECT_EQ(store.q(v)[p].vertex, 0u);  // zeroed
      store.q(v)[p] = {v, uint32_t(p)};
      store.y(v)[p] = float(v) + 0.25f * float(p);
    }
  std::vector<uint32_t> order(V);
  std::iota(order.begin(), order.end(), 0u);
  std::shuffle(order.begin(), order.end(), std::mt19937(11));
  const uint32_t keep = 100;  // a base mesh is left at the end
  for (uint32_t i = 0; i + keep < V; ++i) {
    store.release(order[i]);
    EXPECT_FALSE(store.stored(order[i]));
    const std::size_t live = V - i - 1;
    ASSERT_EQ(store.live_count(), live);
    ASSERT_EQ(store.chunk_count(), (live + Store::kChunkVertices - 1) / Store::kChunkVertices);
    if (i % 997 != 0) continue;  // every vertex checked now and then: slow otherwise
    for (uint32_t k = i + 1; k < V; ++k) {
      const uint32_t v = order[k];
      for (int p = 0; p < P; ++p) {
        ASSERT_EQ(store.q(v)[p].vertex, v);
        ASSERT_EQ(store.q(v)[p].pose, uint32_t(p));
        ASSERT_EQ(store.y(v)[p], float(v) + 0.25f * float(p));
      }
    }
  }
  EXPECT_EQ(store.chunk_count(), 1u);
  for (uint32_t k = V - keep; k < V; ++k) {
    EXPECT_TRUE(store.stored(order[k]));
    EXPECT_EQ(store.q(order[k])[P - 1].vertex, order[k]);
  }
}

// Rigid vertices have no entries at first; one that stops being rigid (a collapse with another
// joint's vertex) acquires them, and the others keep theirs whatever moves.
TEST(PoseStore, VerticesWithoutEntriesAcquireThemLater) {
  using Store = pm::detail::PoseStore<Value, float>;
  const uint32_t V = 3 * Store::kChunkVertices + 5;
  const int P = 2;
  std::vector<uint8_t> stored(V);
  for (uint32_t v = 0; v < V; ++v) stored[v] = v % 3 != 0;  // every third without
  Store store;
  store.allocate(stored, P);
  const uint32_t with = V - (V + 2) / 3;
  ASSERT_EQ(store.live_count(), with);
  ASSERT_EQ(store.chunk_count(), (with + Store::kChunkVertices - 1) / Store::kChunkVertices);
  for (uint32_t v = 0; v < V; ++v) {
    ASSERT_EQ(store.stored(v), bool(stored[v]));
    if (!stored[v]) continue;
    for (int p = 0; p < P; ++p) store.q(v)[p] = {v, uint32_t(p)};
  }
  store.release(0);  // nothing to give up
  ASSERT_EQ(store.live_count(), with);
  // Every vertex without entries acquires them, while every fourth with them gives them up.
  std::size_t live = with;
  for (uint32_t v = 0; v < V; ++v) {
    if (stored[v] && v % 4 == 1) {
      store.release(v);
      --live;
    } else if (!stored[v]) {
      store.acquire(v);
      ++live;
      for (int p = 0; p < P; ++p) {
        ASSERT_EQ(store.q(v)[p].vertex, 0u);  // zeroed
        store.q(v)[p] = {v, uint32_t(p)};
      }
    }
    ASSERT_EQ(store.live_count(), live);
    ASSERT_EQ(store.chunk_count(), (live + Store::kChunkVertices - 1) / Store::kChunkVertices);
  }
  for (uint32_t v = 0; v < V; ++v) {
    const bool has = !(stored[v] && v % 4 == 1);
    ASSERT_EQ(store.stored(v), has) << v;
    if (!has) continue;
    for (int p = 0; p < P; ++p) ASSERT_EQ(store.q(v)[p].vertex, v) << v;
  }
}

}  // namespace
