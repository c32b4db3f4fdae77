// A model of many domains (assets/robot.glb, scripts/make_robot.py: 15 rigid parts under a node
// scaled x100, 4 skinned bellows): world-space errors, one split order, one pixel budget and one
// triangle budget over the whole model.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "pm/build.h"
#include "pm/container.h"
#include "pm/gltf_import.h"
#include "pm/lod_state.h"
#include "pm/skeleton.h"
#include "pm/split_order.h"
#include "test_data.h"

namespace pm {
namespace {

struct Built {
  Scene scene;
  BuildResult result;
};

const Built& robot() {
  static Built b = [] {
    auto scene = load_scene(test::asset("robot.glb"));
    if (!scene) throw std::runtime_error(scene.error().message);
    auto r = build_progressive_meshes(*scene, {});
    if (!r) throw std::runtime_error(r.error().message);
    return Built{std::move(*scene), std::move(*r)};
  }();
  return b;
}

std::size_t total_faces(const std::vector<ProgressiveMesh>& domains) {
  std::size_t n = 0;
  for (const ProgressiveMesh& d : domains) n += d.face_count();
  return n;
}

// Bounding sphere of the rest pose in world units, as pmview computes it (rigid parts through
// their node, skinned ones through their palette).
std::pair<glm::vec3, float> world_sphere(const Scene& s) {
  const std::vector<glm::mat4> g = global_transforms(s, rest_pose(s));
  glm::vec3 lo(INFINITY), hi(-INFINITY);
  for (const Primitive& p : s.primitives) {
    const std::vector<glm::mat4> palette = p.skin >= 0 ? joint_matrices(s, p.skin, g) : std::vector<glm::mat4>{};
    for (std::size_t v = 0; v < p.positions.size(); ++v) {
      glm::vec3 x = p.skin >= 0 ? skin_point(palette, p.joints[v], p.weights[v], kMaxInfluences, p.positions[v])
                                : glm::vec3(g[std::size_t(p.node)] * glm::vec4(p.positions[v], 1));
      lo = glm::min(lo, x);
      hi = glm::max(hi, x);
    }
  }
  return {0.5f * (lo + hi), 0.5f * glm::length(hi - lo)};
}

TEST(WorldErrors, RobotDomainsScaledByTheirTransform) {
  const Built& b = robot();
  ASSERT_EQ(b.result.domains.size(), 19u);
  int rigid = 0, skinned = 0;
  for (std::size_t d = 0; d < b.result.domains.size(); ++d) {
    const double s = b.result.stats[d].world_scale;
    if (b.result.domains[d].skin < 0) {
      ++rigid;
      EXPECT_NEAR(s, 100.0, 1e-3) << "rigid domain " << d;  // the x100 node above the joints
    } else {
      ++skinned;
      EXPECT_NEAR(s, 1.0, 1e-4) << "skinned domain " << d;  // bind space is the world
    }
  }
  EXPECT_EQ(rigid, 15);
  EXPECT_EQ(skinned, 4);
  // Every base error in world units is a sizeable fraction of its part (parts are 4-40 cm),
  // not the hundredth of it that mesh units give.
  for (const ProgressiveMesh& d : b.result.domains) {
    ASSERT_GT(d.vsplit_count(), 0u);
    EXPECT_GT(d.errors[0], 0.005f);
    EXPECT_LT(d.errors[0], 0.5f);
  }
}

TEST(WorldErrors, UnscaledModelKeepsItsErrors) {
  // The hand has no scaled node and its skinning matrices are the identity at rest.
  auto scene = load_scene(test::asset("hand.glb"));
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  BuildOptions o;
  o.poses.frames_per_clip = 2;
  o.max_collapses = 200;
  auto r = build_progressive_meshes(*scene, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_NEAR(r->stats[0].world_scale, 1.0, 1e-4);
}

// The domain's omitted error at each of its levels: what a model level's omitted error is made of.
float omitted(const ProgressiveMesh& pm, std::size_t level) {
  return level < pm.vsplit_count() ? pm.errors[level] : 0.0f;
}

TEST(SplitOrder, MergesEveryDomainByCost) {
  const Built& b = robot();
  const SplitOrder order(b.result.domains);
  std::size_t splits = 0;
  for (const ProgressiveMesh& d : b.result.domains) {
    splits += d.vsplit_count();
    ASSERT_EQ(d.costs.size(), d.vsplit_count());
  }
  ASSERT_EQ(order.max_level(), splits);
  ASSERT_EQ(order.domain_count(), b.result.domains.size());
  for (std::size_t i = 1; i < order.max_level(); ++i) ASSERT_LE(order.errors()[i], order.errors()[i - 1]) << i;
  EXPECT_EQ(order.error_at(order.max_level()), 0.0f);
  EXPECT_EQ(order.triangles(order.max_level()), total_faces(b.result.domains));
  // Each domain's own splits sit in the merged order in their own order, under their domain, and
  // the merged costs are non-increasing: a prefix is the budget's best split over the domains.
  std::vector<float> merged_cost(order.max_level());
  for (std::size_t d = 0; d < b.result.domains.size(); ++d)
    for (std::size_t k = 0; k < b.result.domains[d].vsplit_count(); ++k) {
      ASSERT_EQ(order.domain_of(order.model_split(d, k)), d);
      merged_cost[order.model_split(d, k)] = b.result.domains[d].costs[k];
      if (k > 0) {
        ASSERT_GT(order.model_split(d, k), order.model_split(d, k - 1));
      }
    }
  for (std::size_t i = 1; i < merged_cost.size(); ++i) ASSERT_LE(merged_cost[i], merged_cost[i - 1]) << i;
  // The order is not the error order: the costs weigh a split by the area it spoils.
  bool reordered = false;
  for (std::size_t i = 1; i < order.max_level() && !reordered; ++i) {
    const uint32_t d = order.domain_of(i), e = order.domain_of(i - 1);
    reordered = d != e && b.result.domains[d].errors[std::size_t(order.domain_level(d, i))] >
                              b.result.domains[e].errors[std::size_t(order.domain_level(e, i - 1))];
  }
  EXPECT_TRUE(reordered);

  // Walking the model level one split at a time moves exactly one domain by one split, in that
  // domain's own order, and the triangle count follows the LodStates.
  std::vector<LodState> lods;
  for (const ProgressiveMesh& d : b.result.domains) lods.emplace_back(d);
  for (std::size_t level = 0; level <= order.max_level(); level += 7) {
    const std::vector<std::size_t> levels = order.domain_levels(level);
    ASSERT_EQ(SplitOrder::model_level(levels), level);
    std::size_t tris = 0;
    for (std::size_t d = 0; d < lods.size(); ++d) {
      lods[d].set_level(levels[d]);
      tris += lods[d].triangle_count();
    }
    // The error omitted at a model level is the largest that any domain omits at its level.
    float worst = 0.0f;
    for (std::size_t d = 0; d < lods.size(); ++d) worst = std::max(worst, omitted(b.result.domains[d], levels[d]));
    ASSERT_EQ(order.error_at(level), worst) << level;
    ASSERT_EQ(tris, order.triangles(level)) << level;
    if (level + 1 <= order.max_level()) {
      const std::vector<std::size_t> next = order.domain_levels(level + 1);
      std::size_t moved = 0;
      for (std::size_t d = 0; d < next.size(); ++d) moved += next[d] - levels[d];
      ASSERT_EQ(moved, 1u);
      ASSERT_EQ(next[order.domain_of(level)], levels[order.domain_of(level)] + 1);
    }
  }
}

TEST(SplitOrder, OneDomainIsItsOwnOrder) {
  auto scene = load_scene(test::test_model("Fox.glb"));
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  BuildOptions o;
  o.poses.frames_per_clip = 2;
  auto r = build_progressive_meshes(*scene, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  ASSERT_EQ(r->domains.size(), 1u);
  const ProgressiveMesh& pm = r->domains[0];
  const SplitOrder order(r->domains);
  EXPECT_EQ(order.errors(), pm.errors);
  for (std::size_t l = 0; l <= pm.vsplit_count(); l += 13) EXPECT_EQ(order.domain_level(0, l), l);
  for (std::size_t t : {std::size_t(0), std::size_t(100), std::size_t(300), pm.face_count()}) {
    EXPECT_EQ(order.level_for_triangles(t), level_for_triangles(pm, t)) << t;
    const std::size_t l = order.level_with_triangles(t);
    EXPECT_GE(order.triangles(l), std::min(t, pm.face_count()));
    if (l > 0) {
      EXPECT_LT(order.triangles(l - 1), t);
    }
  }
  for (float d : {0.5f, 5.0f, 50.0f}) EXPECT_EQ(select_level(order, d, {}), select_level(pm, d, {}));
}

// The case of the issue: auto LOD with tau 1 px keeps the robot whole near the camera and cuts it
// far away, because every domain's error is in world units and one budget selects them all.
TEST(SplitOrder, RobotAutoLodKeepsItsPartsNearAndCutsFar) {
  const Built& b = robot();
  const SplitOrder order(b.result.domains);
  const auto [centre, radius] = world_sphere(b.scene);
  ASSERT_GT(radius, 0.8f);  // 1.8 m tall and wide: the sphere is in world units
  ASSERT_LT(radius, 1.5f);
  const std::size_t total = total_faces(b.result.domains);
  for (float height : {480.0f, 720.0f}) {
    SelectOptions o;
    o.tau_px = 1.0f;
    o.viewport_height = height;
    // pmview's LOD distance: camera at k radii from the centre, measured to the sphere's surface.
    auto kept = [&](float k) { return double(order.triangles(select_level(order, (k - 1.0f) * radius, o))) / double(total); };
    EXPECT_GE(kept(1.5f), 0.8) << height;
    EXPECT_LT(kept(40.0f), 0.3) << height;
    std::printf("robot, %.0f px viewport, tau 1 px: %.1f%% of %zu triangles at 1.5 radii, %.1f%% at 40 radii\n", height,
                100 * kept(1.5f), total, 100 * kept(40.0f));
    // In mesh units (the errors before the conversion) the rigid parts, authored at 1/100 of the
    // world, claim a hundredth of their error and fall apart near the camera.
    std::vector<ProgressiveMesh> mesh_units = b.result.domains;
    for (std::size_t d = 0; d < mesh_units.size(); ++d) {
      for (float& e : mesh_units[d].errors) e = float(e / b.result.stats[d].world_scale);
      for (float& c : mesh_units[d].costs) c = float(c / std::pow(b.result.stats[d].world_scale, 4.0));
    }
    const SplitOrder unscaled(mesh_units);
    EXPECT_LT(double(unscaled.triangles(select_level(unscaled, 0.5f * radius, o))) / double(total), 0.6) << height;
    // No domain is coarser than its own errors allow with the same tau (it may be finer: the
    // order is the budget's, and a prefix reaches a domain's last needed split through others').
    const std::vector<std::size_t> levels = order.domain_levels(select_level(order, 0.5f * radius, o));
    for (std::size_t d = 0; d < levels.size(); ++d)
      EXPECT_GE(levels[d], select_level(b.result.domains[d], 0.5f * radius, o)) << d;
    // No part is left at its base mesh near the camera (the shattered head of mesh units).
    for (std::size_t d = 0; d < levels.size(); ++d)
      EXPECT_GT(levels[d], b.result.domains[d].vsplit_count() / 2) << "domain " << d << " at " << height;
  }
}

// The squared error (world units^4, as the split costs count it) that the splits a level leaves out
// would take away, over every domain.
double omitted_cost(const std::vector<ProgressiveMesh>& domains, const std::vector<std::size_t>& levels) {
  double sum = 0.0;
  for (std::size_t d = 0; d < domains.size(); ++d)
    for (std::size_t i = levels[d]; i < domains[d].vsplit_count(); ++i)
      sum += double(domains[d].costs[i]) * double(domains[d].face_offsets[i + 1] - domains[d].face_offsets[i]);
  return sum;
}

// One triangle budget over the whole model: the level that meets the target spends it where it
// takes away the most squared error, so small parts are not cut to a few triangles while big flat
// ones keep theirs (what one ratio per domain did). (Its RMS error against one ratio per domain,
// measured: tests/quality_test.cpp, QualityWholeModel.)
TEST(SplitOrder, OneBudgetSpendsWhereErrorIsLargest) {
  const Built& b = robot();
  const SplitOrder order(b.result.domains);
  const std::size_t total = total_faces(b.result.domains);
  for (double f : {0.25, 0.1}) {
    const std::size_t level = order.level_with_fraction(f);
    EXPECT_GE(double(order.triangles(level)), f * double(total));
    if (level > 0) {
      EXPECT_LT(double(order.triangles(level - 1)), f * double(total));
    }
    // The largest omitted error of any domain is the model level's.
    const std::vector<std::size_t> levels = order.domain_levels(level);
    float worst = 0.0f;
    for (std::size_t d = 0; d < levels.size(); ++d) worst = std::max(worst, omitted(b.result.domains[d], levels[d]));
    EXPECT_EQ(worst, order.error_at(level));
    // Against one ratio per domain (which keeps at least as many triangles), the squared error
    // left out is smaller: that is what merging by cost minimises.
    std::vector<std::size_t> per_domain;
    std::size_t per_domain_tris = 0;
    for (const ProgressiveMesh& pm : b.result.domains) {
      std::size_t l = 0;
      while (l < pm.vsplit_count() && double(pm.base_face_count() + pm.face_offsets[l]) < f * double(pm.face_count())) ++l;
      per_domain.push_back(l);
      per_domain_tris += pm.base_face_count() + pm.face_offsets[l];
    }
    EXPECT_GE(per_domain_tris, order.triangles(level)) << f;
    const double one = omitted_cost(b.result.domains, levels), each = omitted_cost(b.result.domains, per_domain);
    EXPECT_LT(one, each) << f;
    std::printf("one budget at %.0f%%: %zu triangles, omitted squared error %.4g (one ratio per domain: %zu, %.4g)\n",
                100 * f, order.triangles(level), one, per_domain_tris, each);
  }
}

TEST(SplitOrder, ContainerKeepsWorldErrors) {
  const Built& b = robot();
  const std::string path = test::temp_path("robot_world.pm.glb");
  auto w = write_container(b.scene, b.result, path);
  ASSERT_TRUE(w.ok()) << w.error().message;
  auto c = load_container(path);
  ASSERT_TRUE(c.ok()) << c.error().message;
  ASSERT_EQ(c->domains.size(), b.result.domains.size());
  for (std::size_t d = 0; d < c->domains.size(); ++d) {
    EXPECT_EQ(c->domains[d].errors, b.result.domains[d].errors);
    EXPECT_EQ(c->domains[d].costs, b.result.domains[d].costs);
  }
  EXPECT_EQ(SplitOrder(c->domains).errors(), SplitOrder(b.result.domains).errors());
}

// Domains without costs (containers before 2.3) merge by error: a common error threshold gives
// every domain its level.
TEST(SplitOrder, WithoutCostsMergesByError) {
  std::vector<ProgressiveMesh> domains = robot().result.domains;
  domains[3].costs.clear();  // one domain without them is enough
  const SplitOrder order(domains);
  for (std::size_t d = 0; d < domains.size(); ++d)
    for (std::size_t k = 0; k < domains[d].vsplit_count(); ++k)
      ASSERT_EQ(order.errors()[order.model_split(d, k)], domains[d].errors[k]) << d << " " << k;
  for (std::size_t level = 0; level < order.max_level(); level += 11) {
    const std::vector<std::size_t> levels = order.domain_levels(level);
    const float e = order.error_at(level);
    for (std::size_t d = 0; d < domains.size(); ++d) {
      const auto& errs = domains[d].errors;
      ASSERT_LE(std::size_t(std::count_if(errs.begin(), errs.end(), [&](float x) { return x > e; })), levels[d]);
      ASSERT_LE(levels[d], std::size_t(std::count_if(errs.begin(), errs.end(), [&](float x) { return x >= e; })));
    }
  }
}

}  // namespace
}  // namespace pm
