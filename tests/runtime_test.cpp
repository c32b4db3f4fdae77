// Level selection and geomorphs on a real stream (the hand asset).
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "pm/build.h"
#include "pm/geomorph.h"
#include "pm/gltf_import.h"
#include "pm/select.h"
#include "pm/skeleton.h"
#include "test_data.h"

namespace pm {
namespace {

struct Model {
  Scene scene;
  ProgressiveMesh pm;
};

const Model& hand() {
  static Model m = [] {
    auto scene = load_scene(test::asset("hand.glb"));
    if (!scene) throw std::runtime_error(scene.error().message);
    auto r = build_progressive_meshes(*scene, {});
    if (!r) throw std::runtime_error(r.error().message);
    return Model{std::move(*scene), r->domains[0]};
  }();
  return m;
}

TEST(Select, ProjectedErrorFormula) {
  SelectOptions o;
  o.viewport_height = 1000;
  o.fovy = 2.0f * std::atan(0.5f);  // tan(fovy/2) = 0.5
  EXPECT_FLOAT_EQ(projected_error(0.01f, 10.0f, o), 0.01f * 1000 / (2 * 10 * 0.5f));
}

TEST(Select, MonotoneInDistanceAndMeetsTheBudget) {
  const ProgressiveMesh& pm = hand().pm;
  ASSERT_TRUE(validate(pm));
  SelectOptions o;
  std::size_t prev = pm.vsplit_count() + 1;
  bool moved = false;
  for (float d = 0.01f; d < 100.0f; d *= 1.1f) {
    std::size_t l = select_level(pm, d, o);
    ASSERT_LE(l, prev) << "distance " << d;  // farther never refines
    moved |= l != prev && prev <= pm.vsplit_count();
    prev = l;
    float omitted = l < pm.vsplit_count() ? pm.errors[l] : 0.0f;
    EXPECT_LE(projected_error(omitted, d, o), o.tau_px * 1.0001f);
    if (l > 0) {
      EXPECT_GT(projected_error(pm.errors[l - 1], d, o), o.tau_px);  // the coarsest such level
    }
  }
  EXPECT_TRUE(moved);
  EXPECT_GE(select_level(pm, 1e-6f, o), select_level(pm, 0.01f, o));
  EXPECT_EQ(select_level(pm, 1e6f, o), 0u);
}

TEST(Select, HysteresisHoldsInsideTheBandAndLeavesOutside) {
  const ProgressiveMesh& pm = hand().pm;
  SelectOptions o;
  o.coarsen_ratio = 0.7f;
  // Find a distance with a mid level, then wiggle the distance by less than the band.
  float d = 0.05f;
  while (select_level(pm, d, o) > pm.vsplit_count() / 2) d *= 1.05f;
  std::size_t l = select_level(pm, d, o);
  ASSERT_GT(l, 0u);
  std::size_t cur = l;
  for (int k = 0; k < 50; ++k) {
    float dk = d * (k % 2 ? 1.2f : 1.0f);  // 20% farther: still under 1/0.7 of the budget
    cur = select_level(pm, dk, o, cur);
    EXPECT_EQ(cur, l) << "flickered at step " << k;
  }
  // Far enough: coarsens to the level for 0.7 tau; near: refines to the level for tau.
  EXPECT_LT(select_level(pm, 4 * d, o, l), l);
  EXPECT_EQ(select_level(pm, 4 * d, o, l), [&] { SelectOptions s = o; s.tau_px *= 0.7f; return select_level(pm, 4 * d, s); }());
  EXPECT_GT(select_level(pm, d / 4, o, l), l);
  EXPECT_EQ(select_level(pm, d / 4, o, l), select_level(pm, d / 4, o));
  // Never outside [level for tau, level for 0.7 tau].
  std::mt19937 rng(3);
  for (int k = 0; k < 200; ++k) {
    float dk = 0.02f * std::pow(1000.0f, float(rng() % 1000) / 1000.0f);
    std::size_t c = rng() % (pm.vsplit_count() + 1);
    std::size_t r = select_level(pm, dk, o, c);
    SelectOptions s = o;
    s.tau_px *= o.coarsen_ratio;
    EXPECT_GE(r, select_level(pm, dk, o));
    EXPECT_LE(r, select_level(pm, dk, s));
  }
}

TEST(Select, LevelForTriangles) {
  const ProgressiveMesh& pm = hand().pm;
  EXPECT_EQ(level_for_triangles(pm, 0), 0u);
  EXPECT_EQ(level_for_triangles(pm, pm.face_count()), pm.vsplit_count());
  for (std::size_t t : {std::size_t(100), std::size_t(1000), std::size_t(3000)}) {
    std::size_t l = level_for_triangles(pm, t);
    EXPECT_LE(pm.base_face_count() + pm.face_offsets[l], t);
    if (l < pm.vsplit_count()) {
      EXPECT_GT(pm.base_face_count() + pm.face_offsets[l + 1], t);
    }
  }
}

// Zero area within tolerance.
bool degenerate(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
  return glm::length(glm::cross(b - a, c - a)) <= 1e-10f;
}

// The geomorphed fine level at blend 0 draws the coarse level: every face slot live at `coarse`
// has, corner by corner, the coarse wedge's position and skinning; the faces added since are
// degenerate. At blend 1 it draws the fine level exactly.
void expect_blend_ends(const ProgressiveMesh& pm, std::size_t coarse, std::size_t fine) {
  LodState lod(pm);
  Geomorph g(pm, lod, {0.3f});
  g.set_target(fine);
  g.finish();
  ASSERT_EQ(lod.level(), fine);
  g.set_blend(coarse, fine, 0.0f);
  LevelMesh a = level_mesh(pm, coarse), b = level_mesh(pm, fine);
  std::size_t open = 0;
  for (std::size_t p = 0; p < pm.primitives.size(); ++p) {
    const std::size_t f0 = pm.primitives[p].face_begin;
    for (std::size_t f = f0; f < f0 + b.active_faces[p]; ++f) {
      if (f < f0 + a.active_faces[p]) {  // a slot live at both levels
        for (int k = 0; k < 3; ++k) {
          uint32_t wb = b.indices[3 * f + k], wa = a.indices[3 * f + k];
          ASSERT_EQ(g.positions()[wb], pm.positions[wa]) << "level " << coarse << "->" << fine << " slot " << f;
          ASSERT_EQ(g.normals()[wb], pm.normals[wa]);
          // Same influences (order may differ).
          for (int s = 0; s < kMaxInfluences; ++s) {
            float w = 0;
            for (int t = 0; t < kMaxInfluences; ++t)
              if (pm.joints[wa][t] == g.joints()[wb][s]) w += pm.weights[wa][t];
            if (g.weights()[wb][s] > 0) {
              ASSERT_EQ(g.weights()[wb][s], w);
            }
          }
        }
      } else {
        const uint32_t* t = &b.indices[3 * f];
        if (degenerate(g.positions()[t[0]], g.positions()[t[1]], g.positions()[t[2]])) continue;
        // Only a face with a wedge whose stream gives no parent (its source is inferred) may stay open.
        bool orphan = false;
        for (int k = 0; k < 3; ++k)
          for (uint32_t x = t[k]; x != kNoParent && !orphan; x = pm.parent[x] == x ? kNoParent : pm.parent[x])
            orphan = x >= pm.primitives[p].wedge_begin + pm.primitives[p].base_wedges &&
                     (pm.parent[x] == kNoParent || pm.parent[x] == x);  // self: a piece that reappears
        ASSERT_TRUE(orphan) << "new slot " << f << " is not degenerate at blend 0";
        ++open;
      }
    }
  }
  const std::size_t added = pm.face_offsets[fine] - pm.face_offsets[coarse];
  EXPECT_LE(open, std::max<std::size_t>(2, added / 1000)) << "new faces left open at blend 0 (of " << added << ")";
  if (open) std::printf("geomorph %zu->%zu: %zu new face(s) not closed at blend 0 (parentless wedges in the stream)\n", coarse, fine, open);
  g.set_blend(coarse, fine, 1.0f);
  for (std::size_t f = 0; f < b.indices.size(); ++f) {
    uint32_t w = b.indices[f];
    ASSERT_EQ(g.positions()[w], pm.positions[w]);
    ASSERT_EQ(g.normals()[w], pm.normals[w]);
    ASSERT_EQ(g.joints()[w], pm.joints[w]);
    ASSERT_EQ(g.weights()[w], pm.weights[w]);
  }
}

TEST(Geomorph, BlendZeroIsCoarseBlendOneIsFine) {
  const ProgressiveMesh& pm = hand().pm;
  const std::size_t n = pm.vsplit_count();
  expect_blend_ends(pm, 0, n);
  expect_blend_ends(pm, n / 2, n);
  expect_blend_ends(pm, n / 4, n / 4 + 1);
  expect_blend_ends(pm, 10, n / 3);
  // A second real model (its stream has wedges without a parent too).
  auto scene = load_scene(test::test_model("BCN_Epileptic.glb"));
  ASSERT_TRUE(scene);
  auto r = build_progressive_meshes(*scene, {});
  ASSERT_TRUE(r);
  const ProgressiveMesh& bcn = r->domains[0];
  expect_blend_ends(bcn, 0, bcn.vsplit_count());
  expect_blend_ends(bcn, bcn.vsplit_count() / 2, bcn.vsplit_count() - 3);
}

TEST(Geomorph, BlendZeroSkinsLikeTheCoarseLevel) {
  // Posed space: the blended influences make LBS at blend 0 land on the coarse level's vertices.
  const Model& m = hand();
  const ProgressiveMesh& pm = m.pm;
  auto J = joint_matrices(m.scene, pm.skin, global_transforms(m.scene, sample_clip(m.scene, 0, 0.5f * (m.scene.clips[0].start + m.scene.clips[0].end))));
  const std::size_t coarse = pm.vsplit_count() / 3, fine = pm.vsplit_count();
  LodState lod(pm);
  Geomorph g(pm, lod);
  g.set_target(fine);
  g.finish();
  g.set_blend(coarse, fine, 0.0f);
  LevelMesh a = level_mesh(pm, coarse), b = level_mesh(pm, fine);
  const std::size_t f0 = pm.primitives[0].face_begin;
  for (std::size_t c = 3 * f0; c < 3 * (f0 + a.active_faces[0]); ++c) {
    uint32_t wb = b.indices[c], wa = a.indices[c];
    glm::vec3 x = skin_point(J, g.joints()[wb], g.weights()[wb], kMaxInfluences, g.positions()[wb]);
    glm::vec3 y = skin_point(J, pm.joints[wa], pm.weights[wa], kMaxInfluences, pm.positions[wa]);
    ASSERT_LT(glm::length(x - y), 1e-5f) << "corner " << c;
  }
}

// Morph target deltas blend too: at blend 0 every corner live at the coarse level draws the
// coarse wedge's delta (so the hand's fist, applied, lands on the coarse surface), at blend 1
// the fine wedge's own.
TEST(Geomorph, BlendZeroMorphsLikeTheCoarseLevel) {
  const ProgressiveMesh& pm = hand().pm;
  std::size_t fist = pm.attributes.size();
  for (std::size_t k = 0; k < pm.attributes.size(); ++k)
    if (pm.attributes[k].kind == AttributeKind::kMorph && pm.attributes[k].name == "POSITION") fist = k;
  ASSERT_LT(fist, pm.attributes.size()) << "the hand has no POSITION morph target";
  const std::vector<float>& own = pm.attributes[fist].values;
  const std::size_t n = pm.vsplit_count(), coarse = n / 4;
  LodState lod(pm);
  Geomorph g(pm, lod, {0.3f});
  g.set_target(n);
  g.finish();
  ASSERT_EQ(g.morph_deltas().size(), 2u);  // the fist's POSITION and NORMAL deltas
  const std::size_t k = g.morph_deltas()[0].name == "POSITION" ? 0 : 1;
  ASSERT_EQ(g.morph_deltas()[k].name, "POSITION");
  auto drawn = [&](uint32_t w) {
    const std::vector<float>& v = g.morph_deltas()[k].values;
    return glm::vec3(v[3 * w], v[3 * w + 1], v[3 * w + 2]);
  };
  auto delta = [&](uint32_t w) { return glm::vec3(own[3 * w], own[3 * w + 1], own[3 * w + 2]); };
  ASSERT_TRUE(g.morph_deltas()[k].values == own);
  g.set_blend(coarse, n, 0.0f);
  const LevelMesh a = level_mesh(pm, coarse), b = level_mesh(pm, n);
  std::size_t moved = 0;
  const std::size_t f0 = pm.primitives[0].face_begin;
  for (std::size_t c = 3 * f0; c < 3 * (f0 + a.active_faces[0]); ++c) {
    const uint32_t wb = b.indices[c], wa = a.indices[c];
    ASSERT_EQ(drawn(wb), delta(wa)) << "corner " << c;
    ASSERT_EQ(g.positions()[wb] + drawn(wb), pm.positions[wa] + delta(wa)) << "corner " << c;
    moved += delta(wb) != delta(wa);
  }
  EXPECT_GT(moved, 100u);  // corners whose own delta differs from the coarse one's
  g.set_blend(coarse, n, 0.5f);
  g.set_blend(coarse, n, 1.0f);
  EXPECT_TRUE(g.morph_deltas()[k].values == own);
  g.set_target(coarse);
  g.finish();
  EXPECT_TRUE(g.morph_deltas()[k].values == own);  // the retired wedges are reset to their own
}

TEST(Geomorph, AnySequenceEndsAtTargetWithOwnAttributes) {
  const ProgressiveMesh& pm = hand().pm;
  LodState lod(pm);
  Geomorph g(pm, lod, {0.2f});
  std::mt19937 rng(11);
  const std::size_t n = pm.vsplit_count();
  for (int step = 0; step < 400; ++step) {
    if (rng() % 4 == 0) {
      g.set_target(rng() % (n + 1));
    } else if (rng() % 2) {
      g.set_target(std::min(n, g.target() + rng() % 50));
    } else {
      g.set_target(g.target() - std::min<std::size_t>(g.target(), rng() % 50));
    }
    g.update(0.01f * float(rng() % 10));
    // Whatever is live stays inside the stream: level between target and the finest pending.
    ASSERT_LE(lod.level(), n);
    ASSERT_GE(lod.level(), g.target()) << "refinement is applied at once";
  }
  for (int k = 0; k < 30; ++k) g.update(0.05f);  // 1.5 s > any blend
  EXPECT_FALSE(g.blending());
  EXPECT_EQ(lod.level(), g.target());
  EXPECT_EQ(g.positions(), pm.positions);
  EXPECT_EQ(g.weights(), pm.weights);
  LevelMesh m = level_mesh(pm, lod.level());
  EXPECT_TRUE(std::equal(m.indices.begin(), m.indices.begin() + 3 * m.active_faces[0], lod.indices().begin()));
}

TEST(Geomorph, CoarseningWaitsForTheBlend) {
  const ProgressiveMesh& pm = hand().pm;
  LodState lod(pm);
  Geomorph g(pm, lod, {1.0f});
  g.set_target(pm.vsplit_count());
  g.finish();
  g.set_target(100);
  EXPECT_EQ(lod.level(), pm.vsplit_count());  // still drawing the fine faces while they shrink
  g.update(0.5f);
  EXPECT_EQ(lod.level(), pm.vsplit_count());
  g.update(0.51f);
  EXPECT_EQ(lod.level(), 100u);
  EXPECT_FALSE(g.blending());
  // Instant when the duration is 0.
  Geomorph h(pm, lod, {0.0f});
  h.set_target(7);
  EXPECT_EQ(lod.level(), 7u);
}

}  // namespace
}  // namespace pm
