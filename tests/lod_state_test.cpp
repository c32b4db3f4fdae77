// LodState against from-scratch reconstruction, on a real stream, for random level sequences.
#include <gtest/gtest.h>

#include <random>

#include "pm/build.h"
#include "pm/gltf_import.h"
#include "pm/lod_state.h"
#include "test_data.h"

namespace pm {
namespace {

ProgressiveMesh build_bcn() {
  auto scene = load_scene(test::test_model("BCN_Epileptic.glb"));
  if (!scene) throw std::runtime_error(scene.error().message);
  auto r = build_progressive_meshes(*scene, {});
  if (!r) throw std::runtime_error(r.error().message);
  return r->domains[0];
}

void expect_live_equal(const ProgressiveMesh& pm, const LodState& s) {
  LevelMesh m = level_mesh(pm, s.level());
  for (std::size_t p = 0; p < pm.primitives.size(); ++p) {
    ASSERT_EQ(s.active_faces(p), m.active_faces[p]) << "primitive " << p << " level " << s.level();
    std::size_t b = 3 * pm.primitives[p].face_begin, e = b + 3 * m.active_faces[p];
    ASSERT_TRUE(std::equal(s.indices().begin() + b, s.indices().begin() + e, m.indices.begin() + b))
        << "primitive " << p << " level " << s.level();
  }
}

TEST(LodState, RandomRefineCoarsenJumpsMatchReconstruction) {
  ProgressiveMesh pm = build_bcn();
  ASSERT_TRUE(validate(pm));
  LodState s(pm);
  EXPECT_EQ(s.level(), 0u);
  EXPECT_EQ(s.triangle_count(), pm.base_face_count());
  std::mt19937 rng(7);
  const std::size_t n = pm.vsplit_count();
  for (int step = 0; step < 300; ++step) {
    switch (rng() % 3) {
      case 0: s.refine(rng() % 200); break;
      case 1: s.coarsen(rng() % 200); break;
      default: s.set_level(rng() % (n + 1)); break;
    }
    ASSERT_LE(s.level(), n);
    ASSERT_EQ(s.triangle_count(), pm.base_face_count() + pm.face_offsets[s.level()]);
    if (step % 10 == 0) expect_live_equal(pm, s);
  }
  s.set_level(n);
  expect_live_equal(pm, s);
  EXPECT_EQ(s.triangle_count(), pm.face_count());
  EXPECT_EQ(s.refine(5), 0u);
  s.set_level(0);
  expect_live_equal(pm, s);
  EXPECT_EQ(s.coarsen(5), 0u);
}

TEST(LodState, DirtyRangeCoversEveryWrite) {
  ProgressiveMesh pm = build_bcn();
  LodState s(pm);
  s.set_level(pm.vsplit_count() / 2);
  for (int round = 0; round < 20; ++round) {
    std::vector<uint32_t> before = s.indices();
    s.clear_dirty();
    if (round % 2) s.refine(37); else s.coarsen(23);
    LodState::Range d = s.dirty();
    for (std::size_t i = 0; i < before.size(); ++i)
      if (before[i] != s.indices()[i]) {
        ASSERT_TRUE(i >= d.begin && i < d.end) << "index " << i << " written outside the dirty range";
      }
  }
  s.clear_dirty();
  EXPECT_EQ(s.dirty().begin, s.dirty().end);
}

}  // namespace
}  // namespace pm
