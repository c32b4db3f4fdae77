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
    EXPECT_FALSE(store.live(order[i]));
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
    EXPECT_TRUE(store.live(order[k]));
    EXPECT_EQ(store.q(order[k])[P - 1].vertex, order[k]);
  }
}

}  // namespace
