// A character of many parts as real ones come (scripts/make_robot.py --extras, made at test time):
// rigid parts under a x100 node, skinned gloves whose own nodes sit under x100 nodes (glTF ignores
// them), eyes and a visor slit of 1-8 triangles that one budget over the whole model would spend
// entirely, and a morph target on a rigid part. Every output mode builds, no part loses all its
// triangles, errors are world units for every part, and far away the model is at its coarsest.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "pm/container.h"
#include "pm/gltf_import.h"
#include "pm/select.h"
#include "pm/skeleton.h"
#include "pm/split_order.h"
#include "test_data.h"

namespace pm {
namespace {

const std::string& extras_robot() {
  static const std::string path = [] {
    // Per test process: parallel ctest runs each test in a process of its own.
    const std::string p = test::temp_path("robot_extras_" + std::to_string(::getpid()) + ".glb");
    std::string log;
    if (test::run_command("python3 '" PM_SOURCE_DIR "/scripts/make_robot.py' --extras '" + p + "'", &log) != 0) {
      ADD_FAILURE() << "scripts/make_robot.py --extras failed: " << log;
      throw std::runtime_error("cannot make the test robot");
    }
    return p;
  }();
  return path;
}

int pmbuild(const std::string& args, std::string* out) {
  return test::run_command(std::string("'") + PM_PMBUILD + "' " + args, out);
}

// Triangles per glTF mesh that a node of the default scene instances.
std::map<int, std::size_t> triangles_per_mesh(const Scene& s) {
  std::map<int, std::size_t> n;
  for (const Primitive& p : s.primitives) n[p.mesh] += p.indices.size() / 3;
  return n;
}

std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

TEST(ManyParts, TheModelHasWhatTheTestIsAbout) {
  auto scene = load_scene(extras_robot());
  ASSERT_TRUE(scene) << scene.error().message;
  int skinned_under_scaled = 0, morphed_rigid = 0, small = 0;
  const std::vector<glm::mat4> g = global_transforms(*scene, rest_pose(*scene));
  for (const Primitive& p : scene->primitives) {
    const glm::mat4& m = g[std::size_t(p.node)];
    const float node_scale = glm::length(glm::vec3(m[0]));
    if (p.skin >= 0 && node_scale > 1000.0f) ++skinned_under_scaled;  // x100 over x100
    bool morph = false;
    for (const VertexAttribute& a : p.attributes) morph = morph || a.kind == AttributeKind::kMorph;
    if (p.skin < 0 && morph) ++morphed_rigid;
    if (p.indices.size() / 3 <= 8) ++small;
  }
  EXPECT_EQ(skinned_under_scaled, 2);
  EXPECT_EQ(morphed_rigid, 1);
  EXPECT_EQ(small, 3);
}

TEST(ManyParts, EveryRatioAndTargetBuildsAndKeepsEveryPart) {
  auto in = load_scene(extras_robot());
  ASSERT_TRUE(in) << in.error().message;
  const std::map<int, std::size_t> before = triangles_per_mesh(*in);
  const std::vector<std::string> modes = {"--ratio 0.5", "--ratio 0.25", "--ratio 0.1", "--ratio 0.05",
                                          "--ratio 0.02", "--target-tris 300", "--target-tris 1"};
  for (const std::string& mode : modes) {
    const std::string out = test::temp_path("parts_single.glb");
    std::string log;
    ASSERT_EQ(pmbuild("-i '" + extras_robot() + "' -o '" + out + "' " + mode, &log), 0) << mode << ": " << log;
    // The input is named once per message, the output never before it.
    std::istringstream lines(log);
    for (std::string line; std::getline(lines, line);) {
      EXPECT_LE(count(line, extras_robot()), 1u) << mode << ": " << line;
      EXPECT_EQ(count(line, out + ": " + out), 0u) << mode << ": " << line;
    }
    auto lod = load_scene(out);
    ASSERT_TRUE(lod) << mode << ": " << lod.error().message;
    const std::map<int, std::size_t> after = triangles_per_mesh(*lod);
    for (const auto& [mesh, n] : before) {
      ASSERT_TRUE(after.count(mesh)) << mode << ": mesh " << mesh << " is gone";
      EXPECT_GE(after.at(mesh), 1u) << mode << ": mesh " << mesh << " lost all its triangles";
      EXPECT_LE(after.at(mesh), n) << mode << ": mesh " << mesh;
    }
  }
}

TEST(ManyParts, ContainerWithLodsKeepsEveryPartInEveryLevel) {
  const std::string out = test::temp_path("parts.pm.glb");
  std::string log;
  ASSERT_EQ(pmbuild("-i '" + extras_robot() + "' -o '" + out + "' --lods 0.5,0.25,0.1,0.02", &log), 0) << log;
  auto c = load_container(out);
  ASSERT_TRUE(c) << c.error().message;
  std::size_t primitives = 0;
  for (const ProgressiveMesh& d : c->domains)
    for (const PmPrimitive& p : d.primitives) {
      ++primitives;
      EXPECT_GE(p.base_faces, 1u) << "mesh " << p.mesh << " primitive " << p.primitive << ": no face at the coarsest level";
    }
  EXPECT_EQ(primitives, 24u);
  // Each MSFT_lod level is a mesh per part: the writer refused none (it fails on a part without
  // triangles), so the chain has every level.
  std::ifstream f(out, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(bytes.find("MSFT_lod"), std::string::npos);
}

// World-space box diagonal of the rest pose of a domain (or, without one, the whole model): rigid
// parts through their node chain, skinned ones through their skinning matrices alone.
float world_size(const Scene& s, const ProgressiveMesh* d, const std::vector<glm::mat4>& g) {
  glm::vec3 lo(INFINITY), hi(-INFINITY);
  for (const Primitive& p : s.primitives) {
      if (d && std::none_of(d->primitives.begin(), d->primitives.end(),
                            [&](const PmPrimitive& pp) { return p.mesh == pp.mesh && p.index == pp.primitive; }))
        continue;
      const std::vector<glm::mat4> palette = p.skin >= 0 ? joint_matrices(s, p.skin, g) : std::vector<glm::mat4>{};
      for (std::size_t v = 0; v < p.positions.size(); ++v) {
        const glm::vec3 x = p.skin >= 0 ? skin_point(palette, p.joints[v], p.weights[v], kMaxInfluences, p.positions[v])
                                        : glm::vec3(g[std::size_t(p.node)] * glm::vec4(p.positions[v], 1));
        lo = glm::min(lo, x);
        hi = glm::max(hi, x);
      }
    }
  return glm::length(hi - lo);
}

TEST(ManyParts, ErrorsAreWorldUnitsForEveryPart) {
  const std::string out = test::temp_path("parts_errors.pm.glb");
  std::string log;
  ASSERT_EQ(pmbuild("-q -i '" + extras_robot() + "' -o '" + out + "'", &log), 0) << log;
  auto c = load_container(out);
  ASSERT_TRUE(c) << c.error().message;
  const std::vector<glm::mat4> g = global_transforms(c->scene, rest_pose(c->scene));
  int gloves = 0;
  for (const ProgressiveMesh& d : c->domains) {
    if (d.vsplit_count() == 0) continue;
    const float size = world_size(c->scene, &d, g);
    ASSERT_GT(size, 0.0f);
    // The largest omitted error (the coarsest level's) is a fraction of the part, whatever scales
    // sit above it: a skinned part's node transform counted on top of its joints made the gloves'
    // 17 times their size.
    EXPECT_LT(d.errors[0], 0.5f * size) << "domain of mesh " << d.primitives[0].mesh << ", " << size << " m across";
    EXPECT_GT(d.errors[0], 0.01f * size) << "domain of mesh " << d.primitives[0].mesh << ", " << size << " m across";
    if (d.skin >= 0 && size < 0.2f) ++gloves;
  }
  EXPECT_EQ(gloves, 2);
}

TEST(ManyParts, FarAwayTheModelIsAtItsCoarsest) {
  const std::string out = test::temp_path("parts_far.pm.glb");
  std::string log;
  ASSERT_EQ(pmbuild("-q -i '" + extras_robot() + "' -o '" + out + "'", &log), 0) << log;
  auto c = load_container(out);
  ASSERT_TRUE(c) << c.error().message;
  const SplitOrder order(c->domains);
  // pmview's bounding radius of the rest pose, and its default view: 720 px high, 45 degrees.
  const std::vector<glm::mat4> g = global_transforms(c->scene, rest_pose(c->scene));
  const float radius = 0.5f * world_size(c->scene, nullptr, g);
  SelectOptions o;
  o.viewport_height = 720.0f;
  for (float radii : {1000.0f, 100.0f}) {
    const std::size_t level = select_level(order, radii * 2.0f * radius, o);
    const std::size_t coarsest = order.triangles(0);
    EXPECT_LE(double(order.triangles(level)), 1.25 * double(coarsest))
        << "at " << radii << " radii: level " << level << " of " << order.max_level();
    // No part left behind at a fine level while the rest is coarse.
    for (std::size_t d = 0; d < c->domains.size(); ++d) {
      const ProgressiveMesh& pm = c->domains[d];
      const std::size_t at = order.domain_level(d, level);
      EXPECT_LE(double(pm.base_face_count() + pm.face_offsets[at]), 2.0 * double(pm.base_face_count()) + 4.0)
          << "at " << radii << " radii: domain of mesh " << pm.primitives[0].mesh << " at level " << at << " of "
          << pm.vsplit_count();
    }
  }
}

}  // namespace
}  // namespace pm
