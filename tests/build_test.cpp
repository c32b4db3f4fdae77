// The builder on real models: the stream replays the builder's own collapses, the finest level is
// the input, and every level is valid in every training pose.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <set>

#include "pm/build.h"
#include "pm/container.h"
#include "pm/gltf_import.h"
#include "pm/lod_state.h"
#include "pm/poses.h"
#include "pm/skeleton.h"
#include "test_data.h"

namespace pm {
namespace {

Scene load(const std::string& path) {
  auto scene = load_scene(path);
  if (!scene) throw std::runtime_error(scene.error().message);
  return std::move(*scene);
}

BuildResult build(const Scene& scene, const BuildOptions& options = {}) {
  auto r = build_progressive_meshes(scene, options);
  if (!r) throw std::runtime_error(r.error().message);
  return std::move(*r);
}

// A triangle as a comparable key: its corners' bytes, rotated so the smallest corner leads
// (orientation kept).
using Corner = std::vector<uint8_t>;
using TriKey = std::array<Corner, 3>;

template <class T>
void put(Corner& c, const T& v) {
  const uint8_t* p = reinterpret_cast<const uint8_t*>(&v);
  c.insert(c.end(), p, p + sizeof(T));
}

TriKey canonical(std::array<Corner, 3> t) {
  int first = int(std::min_element(t.begin(), t.end()) - t.begin());
  std::rotate(t.begin(), t.begin() + first, t.end());
  return t;
}

Corner pm_corner(const ProgressiveMesh& pm, uint32_t w, bool skin) {
  Corner c;
  put(c, pm.positions[w]);
  if (!pm.normals.empty()) put(c, pm.normals[w]);
  if (!pm.uvs.empty()) put(c, pm.uvs[w]);
  if (skin && pm.influence_sets > 0) {
    put(c, pm.joints[w]);
    put(c, pm.weights[w]);
  }
  return c;
}

std::multiset<TriKey> level_triangles(const ProgressiveMesh& pm, std::size_t level, bool skin = true) {
  LodState s(pm);
  s.set_level(level);
  std::multiset<TriKey> out;
  for (std::size_t p = 0; p < pm.primitives.size(); ++p) {
    std::size_t begin = pm.primitives[p].face_begin;
    for (std::size_t f = begin; f < begin + s.active_faces(p); ++f) {
      std::array<Corner, 3> t;
      for (int k = 0; k < 3; ++k) t[k] = pm_corner(pm, s.indices()[3 * f + k], skin);
      out.insert(canonical(t));
    }
  }
  return out;
}

std::vector<std::string> real_models() {
  return {test::asset("hand.glb"), test::test_model("Fox.glb"), test::test_model("BCN_Epileptic.glb"),
          test::test_model("Testwuson.glb"), test::assimp_model("FBX/animation_with_skeleton.fbx"),
          test::assimp_model("SMD/WusonSMD.smd")};
}

TEST(Build, StreamReplaysTheBuildersOwnCollapses) {
  for (const std::string& path : {test::asset("hand.glb"), test::test_model("BCN_Epileptic.glb")}) {
    SCOPED_TRACE(path);
    Scene scene = load(path);
    BuildResult full = build(scene);
    ASSERT_EQ(full.domains.size(), 1u);
    const ProgressiveMesh& pm = full.domains[0];
    const std::size_t n = pm.vsplit_count();
    ASSERT_GT(n, 100u);
    for (std::size_t m : {std::size_t(1), n / 4, n / 2, n - 3}) {
      BuildOptions o;
      o.max_collapses = m;
      BuildResult partial = build(scene, o);
      ASSERT_EQ(partial.domains[0].vsplit_count(), m);
      // The partial build's base mesh is the builder's mesh after m collapses.
      EXPECT_EQ(level_triangles(partial.domains[0], 0), level_triangles(pm, n - m)) << "after " << m << " collapses";
    }
  }
}

TEST(Build, FinestLevelIsTheInput) {
  for (const std::string& path : real_models()) {
    SCOPED_TRACE(path);
    Scene scene = load(path);
    BuildResult r = build(scene);
    for (const ProgressiveMesh& pm : r.domains) {
      std::multiset<TriKey> expected;
      for (const PmPrimitive& pp : pm.primitives) {
        const Primitive* src = nullptr;
        for (const Primitive& p : scene.primitives)
          if (p.mesh == pp.mesh && p.index == pp.primitive) src = &p;
        ASSERT_NE(src, nullptr);
        for (std::size_t t = 0; t < src->indices.size(); t += 3) {
          std::array<Corner, 3> tri;
          std::set<std::array<float, 3>> distinct;
          for (int k = 0; k < 3; ++k) {
            uint32_t v = src->indices[t + k];
            put(tri[k], src->positions[v]);
            if (!pm.normals.empty()) put(tri[k], src->normals.empty() ? glm::vec3(0) : src->normals[v]);
            if (!pm.uvs.empty()) put(tri[k], src->uvs.empty() ? glm::vec2(0) : src->uvs[v]);
            distinct.insert({src->positions[v].x, src->positions[v].y, src->positions[v].z});
          }
          if (distinct.size() == 3) expected.insert(canonical(tri));
        }
      }
      EXPECT_EQ(level_triangles(pm, pm.vsplit_count(), false), expected);
    }
  }
}

TEST(Build, StreamsAreValidAndReachCoarseLevels) {
  for (const std::string& path : real_models()) {
    SCOPED_TRACE(path);
    Scene scene = load(path);
    BuildResult r = build(scene);
    for (std::size_t d = 0; d < r.domains.size(); ++d) {
      const ProgressiveMesh& pm = r.domains[d];
      auto ok = validate(pm);
      EXPECT_TRUE(ok) << (ok ? "" : ok.error().message);
      EXPECT_LT(pm.base_face_count() * 4, pm.face_count()) << "the coarsest level keeps over a quarter of the faces";
      for (std::size_t i = 1; i < pm.errors.size(); ++i) ASSERT_LE(pm.errors[i], pm.errors[i - 1]);
      // Every wedge a split brings in has a parent to blend from (geomorphs).
      for (const PmPrimitive& pp : pm.primitives)
        for (uint32_t w = pp.wedge_begin + pp.base_wedges; w < pp.wedge_begin + pp.wedge_count; ++w)
          ASSERT_NE(pm.parent[w], kNoParent) << "wedge " << w;
    }
  }
}

TEST(Build, WeightsAreNormalisedAndWithinTheInfluenceLimit) {
  for (const std::string& path : real_models()) {
    SCOPED_TRACE(path);
    Scene scene = load(path);
    BuildResult r = build(scene);
    for (const ProgressiveMesh& pm : r.domains) {
      if (pm.skin < 0) continue;
      const std::size_t joints = scene.skins[pm.skin].joints.size();
      ASSERT_EQ(pm.weights.size(), pm.wedge_count());
      for (std::size_t w = 0; w < pm.wedge_count(); ++w) {
        double sum = 0.0;
        int used = 0;
        for (int k = 0; k < kMaxInfluences; ++k) {
          float x = pm.weights[w][k];
          ASSERT_TRUE(std::isfinite(x) && x >= 0.0f) << "wedge " << w;
          if (x > 0.0f) {
            ++used;
            ASSERT_LT(pm.joints[w][k], joints);
            ASSERT_LT(k, 4 * pm.influence_sets) << "influence past the output's JOINTS sets";
          }
          sum += x;
        }
        ASSERT_NEAR(sum, 1.0, 1e-6) << "wedge " << w;
        ASSERT_GE(used, 1);
      }
    }
  }
}

// Walks every collapse from fine to coarse and checks each face it touches in every training pose:
// it keeps its orientation and does not collapse to zero area.
TEST(Build, NoFaceFlipsOrDegeneratesInAnyTrainingPose) {
  for (const std::string& path : {test::asset("hand.glb"), test::test_model("BCN_Epileptic.glb"),
                                  test::test_model("Testwuson.glb"), test::test_model("Fox.glb")}) {
    SCOPED_TRACE(path);
    Scene scene = load(path);
    BuildResult r = build(scene);
    const ProgressiveMesh& pm = r.domains[0];
    ASSERT_GE(pm.skin, 0);
    const std::size_t P = r.poses.size();
    ASSERT_GT(P, 1u);
    std::vector<std::vector<glm::dvec3>> posed(P, std::vector<glm::dvec3>(pm.wedge_count()));
    for (std::size_t p = 0; p < P; ++p) {
      auto joints = pose_joint_matrices(scene, pm.skin, r.poses[p]);
      for (std::size_t w = 0; w < pm.wedge_count(); ++w)
        posed[p][w] = glm::dvec3(skin_point(joints, pm.joints[w], pm.weights[w], 4 * pm.influence_sets, pm.positions[w]));
    }
    auto normal = [&](const LodState& s, std::size_t p, uint32_t face) {
      const auto& ix = s.indices();
      glm::dvec3 a = posed[p][ix[3 * face]], b = posed[p][ix[3 * face + 1]], c = posed[p][ix[3 * face + 2]];
      return glm::cross(b - a, c - a);
    };
    LodState s(pm);
    s.set_level(pm.vsplit_count());
    std::size_t checked = 0;
    for (std::size_t level = pm.vsplit_count(); level-- > 0;) {
      std::set<uint32_t> faces;
      for (uint32_t c = pm.corner_offsets[level]; c < pm.corner_offsets[level + 1]; ++c) faces.insert(pm.corners[c].corner / 3);
      std::vector<glm::dvec3> fine;
      for (uint32_t f : faces)
        for (std::size_t p = 0; p < P; ++p) fine.push_back(normal(s, p, f));
      s.coarsen(1);
      std::size_t i = 0;
      for (uint32_t f : faces)
        for (std::size_t p = 0; p < P; ++p, ++i) {
          glm::dvec3 n0 = fine[i], n1 = normal(s, p, f);
          ASSERT_GT(glm::length(n1), 0.0) << "face slot " << f << " degenerate at level " << level << " pose " << p;
          ASSERT_GT(glm::dot(n0, n1), 0.0) << "face slot " << f << " flips at level " << level << " pose " << p;
          ++checked;
        }
    }
    EXPECT_GT(checked, pm.vsplit_count());
  }
}

// Body parts in separate primitives (BCN_Epileptic) are one surface: no level opens a crack.
TEST(Build, PrimitivesSharingASkinNeverCrackApart) {
  Scene scene = load(test::test_model("BCN_Epileptic.glb"));
  BuildResult r = build(scene);
  ASSERT_EQ(r.domains.size(), 1u);
  const ProgressiveMesh& pm = r.domains[0];
  ASSERT_EQ(pm.primitives.size(), 3u);
  auto open_edges = [&](std::size_t level) {
    LodState s(pm);
    s.set_level(level);
    std::map<std::pair<std::array<float, 3>, std::array<float, 3>>, int> count;
    for (std::size_t p = 0; p < pm.primitives.size(); ++p)
      for (std::size_t f = pm.primitives[p].face_begin; f < pm.primitives[p].face_begin + s.active_faces(p); ++f)
        for (int k = 0; k < 3; ++k) {
          glm::vec3 a = pm.positions[s.indices()[3 * f + k]], b = pm.positions[s.indices()[3 * f + (k + 1) % 3]];
          std::array<float, 3> x{a.x, a.y, a.z}, y{b.x, b.y, b.z};
          ++count[std::minmax(x, y)];
        }
    std::size_t open = 0;
    for (auto& [e, c] : count) open += c == 1;
    return open;
  };
  const std::size_t finest = open_edges(pm.vsplit_count());
  for (std::size_t level : {std::size_t(0), pm.vsplit_count() / 10, pm.vsplit_count() / 2})
    EXPECT_LE(open_edges(level), finest) << "level " << level;
}

TEST(Build, EveryOptionBuildsAValidStream) {
  Scene scene = load(test::asset("hand.glb"));
  std::vector<BuildOptions> variants(5);
  variants[0].placement = Placement::kPerPose;
  variants[1].combine = PoseCombine::kMax;
  variants[2].weights = WeightRule::kPrinted;
  variants[3].poses.frames_per_clip = 0;
  variants[3].poses.extremes = 0;  // bind pose (and the morph pose) only
  variants[4].poses.extremes = -1;
  variants[4].poses.frames_per_clip = 2;
  for (std::size_t i = 0; i < variants.size(); ++i) {
    SCOPED_TRACE(i);
    BuildResult r = build(scene, variants[i]);
    auto ok = validate(r.domains[0]);
    EXPECT_TRUE(ok) << (ok ? "" : ok.error().message);
    EXPECT_LT(r.domains[0].base_face_count() * 10, r.domains[0].face_count());
  }
  const std::size_t morphs = 1;  // the hand's "fist" target
  EXPECT_EQ(build(scene, variants[3]).poses.size(), 1u + morphs);
  EXPECT_EQ(build(scene, variants[4]).poses.size(), 1u + 2 * scene.clips.size() + 6 * scene.skins[0].joints.size() + morphs);
}

// Eq. 2 as printed gives a vertex that lands on v1 the weights of v2: with the rule corrected,
// a collapse onto an endpoint keeps that endpoint's weights.
TEST(Build, PrintedEq2SwapsTheWeightsOfCollapsesOntoAnEndpoint) {
  Scene scene = load(test::asset("hand.glb"));
  auto count_moved_weights = [&](WeightRule rule) {
    BuildOptions o;
    o.weights = rule;
    BuildResult r = build(scene, o);
    const ProgressiveMesh& pm = r.domains[0];
    std::size_t same_place_new_weights = 0;
    for (std::size_t w = 0; w < pm.wedge_count(); ++w) {
      uint32_t parent = pm.parent[w];
      if (parent == kNoParent) continue;
      if (pm.positions[parent] == pm.positions[w] && pm.weights[parent] != pm.weights[w]) ++same_place_new_weights;
    }
    return same_place_new_weights;
  };
  EXPECT_EQ(count_moved_weights(WeightRule::kBarycentric), 0u);
  EXPECT_GT(count_moved_weights(WeightRule::kPrinted), 20u);
}

}  // namespace
}  // namespace pm

namespace pm {
namespace {

// A model without skins (Khronos 2CylinderEngine from assimp-testmodels: 29 meshes): each mesh is
// its own static domain, simplified in the bind pose alone, and stays a valid stream.
TEST(Build, StaticMeshesAreSimplifiedAsStaticDomains) {
  Scene scene = load(test::assimp_file("glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb"));
  ASSERT_TRUE(scene.skins.empty());
  BuildResult r = build(scene);
  EXPECT_TRUE(r.poses.empty());
  ASSERT_GT(r.domains.size(), 10u);
  std::size_t finest = 0, base = 0;
  for (const ProgressiveMesh& pm : r.domains) {
    EXPECT_EQ(pm.skin, -1);
    EXPECT_EQ(pm.influence_sets, 0);
    EXPECT_TRUE(pm.joints.empty());
    auto ok = validate(pm);
    EXPECT_TRUE(ok) << (ok ? "" : ok.error().message);
    finest += pm.face_count();
    base += pm.base_face_count();
  }
  EXPECT_LT(base * 5, finest);
}

}  // namespace
}  // namespace pm

namespace pm {
namespace {

// JOINTS_1/WEIGHTS_1 in, JOINTS_1/WEIGHTS_1 out: the hand with 8 influences per vertex.
std::string file_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// Every field of a progressive mesh, as bytes, for exact comparison.
std::string pm_bytes(const ProgressiveMesh& pm) {
  std::string out;
  auto add = [&](const auto& v) {
    out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(v[0]));
    out += '|';
  };
  add(pm.positions), add(pm.normals), add(pm.uvs), add(pm.joints), add(pm.weights), add(pm.parent);
  add(pm.base_indices), add(pm.corner_offsets), add(pm.corners), add(pm.face_offsets), add(pm.face_wedges);
  add(pm.errors);
  return out;
}

// The thread count changes nothing: the container written after a build on one thread and on
// several is the same file, and with several domains (built side by side) every domain matches.
TEST(Build, OutputIsTheSameForAnyThreadCount) {
  const Scene hand = load(test::asset("hand.glb"));
  std::string one, many;
  for (int threads : {1, 3}) {
    BuildOptions o;
    o.threads = threads;
    const BuildResult r = build(hand, o);
    const std::string out = test::temp_path("threads" + std::to_string(threads) + ".glb");
    auto written = write_container(hand, r, out);
    ASSERT_TRUE(written) << written.error().message;
    (threads == 1 ? one : many) = file_bytes(out);
  }
  ASSERT_GT(one.size(), 1000u);
  EXPECT_TRUE(one == many) << "container differs between 1 and 3 threads";

  Scene several = hand;  // the hand, plus a static copy and a second static mesh: three domains
  Primitive copy = several.primitives[0];
  copy.skin = -1;
  copy.joints.clear();
  copy.weights.clear();
  copy.influence_sets = 0;
  copy.mesh = 1000;
  several.primitives.push_back(copy);
  copy.mesh = 1001;
  for (glm::vec3& x : copy.positions) x.y *= 0.5f;
  several.primitives.push_back(copy);
  BuildOptions serial;
  serial.threads = 1;
  BuildOptions parallel;
  parallel.threads = 4;
  const BuildResult a = build(several, serial), b = build(several, parallel);
  ASSERT_EQ(a.domains.size(), 3u);
  ASSERT_EQ(b.domains.size(), 3u);
  for (std::size_t d = 0; d < 3; ++d) {
    EXPECT_GT(a.domains[d].vsplit_count(), 100u);
    EXPECT_TRUE(pm_bytes(a.domains[d]) == pm_bytes(b.domains[d])) << "domain " << d;
  }
}

TEST(Build, EightInfluencesUseBothJointSets) {
  Scene scene = load(test::asset("hand.glb"));
  ASSERT_EQ(scene.primitives.size(), 1u);
  Primitive& p = scene.primitives[0];
  const uint16_t joints = uint16_t(scene.skins[0].joints.size());
  for (std::size_t v = 0; v < p.positions.size(); ++v) {
    JointSet j = p.joints[v];
    WeightSet w = p.weights[v];
    constexpr int kEight = 8;
    int used = 0;
    for (int k = 0; k < kMaxInfluences; ++k) used += w[k] > 0.0f;
    for (int k = 0; k < used; ++k) w[k] *= 0.6f;
    // The rest spread over joints the vertex does not use yet.
    uint16_t next = uint16_t((j[0] + 1) % joints);
    for (int k = used; k < kEight; ++k) {
      auto taken = [&](uint16_t x) { return std::find(j.begin(), j.begin() + k, x) != j.begin() + k; };
      while (taken(next)) next = uint16_t((next + 1) % joints);
      j[k] = next;
      w[k] = 0.4f / float(kEight - used);
    }
    p.joints[v] = j;
    p.weights[v] = w;
  }
  p.influence_sets = 2;
  BuildResult r = build(scene);
  const ProgressiveMesh& pm = r.domains[0];
  EXPECT_EQ(pm.influence_sets, 2);
  std::size_t eight = 0;
  for (const WeightSet& w : pm.weights) eight += w[7] > 0.0f;
  EXPECT_GT(eight, pm.wedge_count() / 2);
  ASSERT_TRUE(validate(pm));

  const std::string out = test::temp_path("hand8.glb");
  auto written = write_container(scene, r, out);
  ASSERT_TRUE(written) << written.error().message;
  std::string log;
  EXPECT_EQ(test::run_command("'" PM_SOURCE_DIR "/scripts/validate_gltf.sh' '" + out + "'", &log), 0) << log;
  auto back = load_container(out);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->domains[0].influence_sets, 2);
  ASSERT_EQ(back->domains[0].weights.size(), pm.weights.size());
  for (std::size_t w = 0; w < pm.weights.size(); ++w)
    for (int k = 0; k < kMaxInfluences; ++k) {
      ASSERT_NEAR(back->domains[0].weights[w][k], pm.weights[w][k], 1e-6f) << "wedge " << w;  // renormalised on write
      if (pm.weights[w][k] > 0.0f) {
        ASSERT_EQ(back->domains[0].joints[w][k], pm.joints[w][k]);
      }
    }
}

}  // namespace
}  // namespace pm
