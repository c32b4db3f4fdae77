#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

#include <glm/gtc/matrix_transform.hpp>

#include "gltf_text.h"
#include "pm/gltf_import.h"
#include "pm/poses.h"
#include "pm/skeleton.h"
#include "test_data.h"

namespace pm {
namespace {

using test::GltfText;

constexpr float kPi = std::numbers::pi_v<float>;

Scene load_ok(const std::string& path) {
  Expected<Scene> s = load_scene(path);
  if (!s) throw std::runtime_error("load failed: " + s.error().message);
  return std::move(*s);
}

struct Box {
  glm::vec3 lo{std::numeric_limits<float>::max()}, hi{-std::numeric_limits<float>::max()};
  void add(const glm::vec3& p) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  float diagonal() const { return glm::length(hi - lo); }
};

// Skins every primitive of `skin` with `joints`; returns the posed box and the largest distance
// from the stored (bind) positions. Fails the test on a non-finite point.
std::pair<Box, float> pose_mesh(const Scene& s, int skin, const std::vector<glm::mat4>& joints) {
  Box box;
  float moved = 0.0f;
  for (const Primitive& p : s.primitives) {
    if (p.skin != skin) continue;
    for (size_t v = 0; v < p.positions.size(); ++v) {
      const glm::vec3 y = skin_point(joints, p.joints[v], p.weights[v], 4 * p.influence_sets, p.positions[v]);
      EXPECT_TRUE(std::isfinite(y.x) && std::isfinite(y.y) && std::isfinite(y.z)) << "vertex " << v;
      box.add(y);
      moved = std::max(moved, glm::length(y - p.positions[v]));
    }
  }
  return {box, moved};
}

Box bind_box(const Scene& s, int skin) {
  Box box;
  for (const Primitive& p : s.primitives)
    if (p.skin == skin)
      for (const glm::vec3& x : p.positions) box.add(x);
  return box;
}

// The bind positions are where the rest pose puts the mesh (IBMs invert the rest globals), and
// every clip frame keeps it finite and about its size.
void check_model(const std::string& file, float rest_tolerance) {
  SCOPED_TRACE(file);
  Scene s = load_ok(test::test_model(file));
  const Box bind = bind_box(s, 0);
  ASSERT_GT(bind.diagonal(), 0.0f);
  const auto [rest, moved] = pose_mesh(s, 0, joint_matrices(s, 0, global_transforms(s, rest_pose(s))));
  EXPECT_LT(moved, rest_tolerance * bind.diagonal());
  for (size_t c = 0; c < s.clips.size(); ++c) {
    for (int i = 0; i < 4; ++i) {
      const Clip& clip = s.clips[c];
      const float t = clip.start + (clip.end - clip.start) * float(i) / 3.0f;
      const auto [box, _] = pose_mesh(s, 0, joint_matrices(s, 0, global_transforms(s, sample_clip(s, int(c), t))));
      EXPECT_GT(box.diagonal(), 0.3f * bind.diagonal()) << "clip " << c << " t " << t;
      EXPECT_LT(box.diagonal(), 3.0f * bind.diagonal()) << "clip " << c << " t " << t;
    }
  }
}

TEST(Skeleton, RealModelsSkinSanely) {
  check_model("Fox.glb", 1e-2f);  // its rest TRS is slightly off its bind pose (J - I up to 0.04)
  check_model("BCN_Epileptic.glb", 1e-5f);
  check_model("Testwuson.glb", 1e-5f);
}

glm::quat key_quat(const std::vector<float>& v, size_t i) { return glm::quat(v[i + 3], v[i], v[i + 1], v[i + 2]); }

// Same rotation: q and -q are equal.
void expect_same_rotation(const glm::quat& a, const glm::quat& b, float tol = 1e-5f) {
  EXPECT_NEAR(std::abs(glm::dot(glm::normalize(a), glm::normalize(b))), 1.0f, tol)
      << "(" << a.w << " " << a.x << " " << a.y << " " << a.z << ") vs (" << b.w << " " << b.x << " " << b.y << " "
      << b.z << ")";
}

TEST(Skeleton, SamplingAtKeyTimesGivesTheKeys) {
  Scene s = load_ok(test::test_model("Fox.glb"));
  const Clip& clip = s.clips.at(0);
  int checked = 0;
  for (const Channel& ch : clip.channels) {
    ASSERT_EQ(ch.interpolation, Interpolation::kLinear);
    for (size_t k = 0; k < ch.times.size(); k += 7) {
      const LocalPose pose = sample_clip(s, 0, ch.times[k]);
      const auto n = size_t(ch.node);
      if (ch.path == AnimPath::kRotation) {
        expect_same_rotation(pose.rotation[n], key_quat(ch.values, 4 * k));
      } else {
        const glm::vec3 want(ch.values[3 * k], ch.values[3 * k + 1], ch.values[3 * k + 2]);
        const glm::vec3 got = ch.path == AnimPath::kTranslation ? pose.translation[n] : pose.scale[n];
        EXPECT_NEAR(glm::length(got - want), 0.0f, 1e-5f * (1.0f + glm::length(want)));
      }
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
}

// Two joints 0 -> 1 (1 along x) skinning a quad held by node 2, and one clip that exercises
// every interpolation (see the test below for the key values).
Scene animated_chain() {
  GltfText doc;
  const int pos = doc.floats({0, 0, 0, 2, 0, 0, 2, 1, 0, 0, 1, 0}, "VEC3");
  const int joints = doc.data(std::vector<uint8_t>{0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0}, GltfText::kUByte, "VEC4");
  const int weights = doc.floats({1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, "VEC4");
  const glm::mat4 ibm1 = glm::translate(glm::mat4(1.0f), glm::vec3(-1, 0, 0));
  std::vector<float> ibm(16 * 2);
  for (int i = 0; i < 16; ++i) {
    ibm[size_t(i)] = i % 5 == 0 ? 1.0f : 0.0f;
    ibm[size_t(16 + i)] = (&ibm1[0][0])[i];
  }
  const int ibms = doc.floats(ibm, "MAT4");
  const float r = std::sqrt(0.5f);
  const float c135 = std::cos(1.5f * kPi / 4.0f), s135 = std::sin(1.5f * kPi / 4.0f);  // half of 135 deg
  const int t01 = doc.floats({0, 1}, "SCALAR"), t012 = doc.floats({0, 1, 2}, "SCALAR"), t02 = doc.floats({0, 2}, "SCALAR");
  const int move = doc.floats({0, 0, 0, 2, 4, 6}, "VEC3");
  // identity, 90 deg about z, then 135 deg about z stored negated (slerp must take the short way).
  const int turn = doc.floats({0, 0, 0, 1, 0, 0, r, r, 0, 0, -s135, -c135}, "VEC4");
  const int grow = doc.floats({1, 1, 1, 2, 2, 2}, "VEC3");
  // CUBICSPLINE x: value 0 -> 1 over [0, 2], out-tangent 1 at the first key, others 0.
  const int cubic = doc.floats({0, 0, 0, 0, 0, 0, 1, 0, 0, /**/ 0, 0, 0, 1, 0, 0, 0, 0, 0}, "VEC3");
  const int cubic_turn = doc.floats({0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, /**/ 0, 0, 0, 0, 0, 0, r, r, 0, 0, 0, 0}, "VEC4");
  auto sampler = [](int in, int out, const char* interpolation) {
    return "{\"input\":" + std::to_string(in) + ",\"output\":" + std::to_string(out) + ",\"interpolation\":\"" +
           interpolation + "\"}";
  };
  auto channel = [](int sampler, int node, const char* path) {
    return "{\"sampler\":" + std::to_string(sampler) + ",\"target\":{\"node\":" + std::to_string(node) +
           ",\"path\":\"" + path + "\"}}";
  };
  Expected<Scene> s = doc.load(
      "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(pos) +
      ",\"JOINTS_0\":" + std::to_string(joints) + ",\"WEIGHTS_0\":" + std::to_string(weights) +
      "},\"mode\":6}]}],"
      "\"nodes\":[{\"name\":\"a\",\"children\":[1]},{\"name\":\"b\",\"translation\":[1,0,0]},{\"mesh\":0,\"skin\":0}],"
      "\"skins\":[{\"joints\":[0,1],\"inverseBindMatrices\":" + std::to_string(ibms) + "}],"
      "\"animations\":[{\"name\":\"all\",\"samplers\":[" +
      sampler(t01, move, "LINEAR") + "," + sampler(t012, turn, "LINEAR") + "," + sampler(t01, grow, "STEP") + "," +
      sampler(t02, cubic, "CUBICSPLINE") + "," + sampler(t02, cubic_turn, "CUBICSPLINE") + "],\"channels\":[" +
      channel(0, 1, "translation") + "," + channel(1, 0, "rotation") + "," + channel(2, 1, "scale") + "," +
      channel(3, 0, "translation") + "," + channel(4, 1, "rotation") + "]},"
      "{\"name\":\"idle\",\"samplers\":[" + sampler(t01, grow, "STEP") + "],\"channels\":[" + channel(0, 2, "scale") + "]}]");
  if (!s) throw std::runtime_error(s.error().message);
  return std::move(*s);
}

glm::quat about_z(float degrees) { return glm::angleAxis(degrees * kPi / 180.0f, glm::vec3(0, 0, 1)); }

TEST(Skeleton, Interpolation) {
  const Scene s = animated_chain();
  ASSERT_EQ(s.clips.size(), 2u);
  EXPECT_FLOAT_EQ(s.clips[0].start, 0.0f);
  EXPECT_FLOAT_EQ(s.clips[0].end, 2.0f);

  const LocalPose half = sample_clip(s, 0, 0.5f);
  // LINEAR translation midpoint; LINEAR rotation is a slerp.
  EXPECT_NEAR(glm::length(half.translation[1] - glm::vec3(1, 2, 3)), 0.0f, 1e-6f);
  expect_same_rotation(half.rotation[0], about_z(45));
  // STEP holds the earlier key until the next one.
  EXPECT_EQ(half.scale[1], glm::vec3(1));
  EXPECT_EQ(sample_clip(s, 0, 0.999f).scale[1], glm::vec3(1));
  EXPECT_EQ(sample_clip(s, 0, 1.0f).scale[1], glm::vec3(2));
  // Shortest path even though the last key is stored negated: 90 -> 135 passes 112.5.
  expect_same_rotation(sample_clip(s, 0, 1.5f).rotation[0], about_z(112.5f));
  // CUBICSPLINE (glTF appendix): s = 0.25, dt = 2 -> (s^3 - 2s^2 + s) * 2 * 1 + (-2s^3 + 3s^2) * 1.
  EXPECT_NEAR(half.translation[0].x, 0.28125f + 0.15625f, 1e-6f);
  EXPECT_NEAR(sample_clip(s, 0, 1.0f).translation[0].x, 0.25f + 0.5f, 1e-6f);
  EXPECT_NEAR(sample_clip(s, 0, 2.0f).translation[0].x, 1.0f, 1e-6f);
  // A cubic rotation halfway between identity and 90 deg with zero tangents: normalised, 45 deg.
  const glm::quat mid = sample_clip(s, 0, 1.0f).rotation[1];
  EXPECT_NEAR(glm::length(mid), 1.0f, 1e-6f);
  expect_same_rotation(mid, about_z(45));
  // Outside the clip: clamped to its ends.
  EXPECT_EQ(sample_clip(s, 0, -3.0f).translation[1], glm::vec3(0));
  EXPECT_NEAR(glm::length(sample_clip(s, 0, 9.0f).translation[1] - glm::vec3(2, 4, 6)), 0.0f, 1e-6f);
  expect_same_rotation(sample_clip(s, 0, 9.0f).rotation[0], about_z(135));
  // Nodes no channel targets keep their rest TRS.
  EXPECT_EQ(half.translation[2], glm::vec3(0));
}

TEST(Skeleton, GlobalsAndJointMatrices) {
  const Scene s = animated_chain();
  const LocalPose rest = rest_pose(s);
  EXPECT_EQ(rest.translation[1], glm::vec3(1, 0, 0));
  // The IBMs invert the rest globals, so the rest joint matrices are identities.
  for (const glm::mat4& j : joint_matrices(s, 0, global_transforms(s, rest)))
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(glm::length(j[c] - glm::mat4(1.0f)[c]), 0.0f, 1e-6f);

  // Parent rotation carries the child: joint a at 90 deg sends b's origin (1,0,0) to (0,1,0).
  LocalPose turned = rest;
  turned.rotation[0] = about_z(90);
  const std::vector<glm::mat4> g = global_transforms(s, turned);
  EXPECT_NEAR(glm::length(glm::vec3(g[1][3]) - glm::vec3(0, 1, 0)), 0.0f, 1e-6f);
  const std::vector<glm::mat4> j = joint_matrices(s, 0, g);
  // A point at (2,0,0) bound to b: 1 beyond b's origin along b's x, now along +y.
  JointSet js{};
  WeightSet ws{};
  js[0] = 1;
  ws[0] = 1.0f;
  EXPECT_NEAR(glm::length(skin_point(j, js, ws, 4, {2, 0, 0}) - glm::vec3(0, 2, 0)), 0.0f, 1e-6f);
  // Linear blend: half a, half b.
  js = {0, 1};
  ws = {0.5f, 0.5f};
  const glm::vec3 blended = skin_point(j, js, ws, 4, {2, 0, 0});
  EXPECT_NEAR(glm::length(blended - 0.5f * (glm::vec3(0, 2, 0) + glm::vec3(0, 2, 0))), 0.0f, 1e-6f);
  // Weights are used as given (no renormalisation), and slots past `influences` are ignored.
  ws = {0.25f, 0.0f};
  EXPECT_NEAR(glm::length(skin_point(j, js, ws, 4, {2, 0, 0}) - glm::vec3(0, 0.5f, 0)), 0.0f, 1e-6f);
  ws = {0.0f, 1.0f};
  EXPECT_EQ(skin_point(j, js, ws, 1, {2, 0, 0}), glm::vec3(0));
}

TEST(Skeleton, MatrixNodesKeepTheirMatrix) {
  Scene s;
  s.nodes.resize(2);
  s.nodes[1].has_matrix = true;
  s.nodes[1].matrix = glm::translate(glm::mat4(1.0f), glm::vec3(0, 0, 5));
  s.nodes[1].parent = 0;
  s.nodes[0].children = {1};
  s.nodes[0].translation = glm::vec3(1, 0, 0);
  const std::vector<glm::mat4> g = global_transforms(s, rest_pose(s));
  EXPECT_EQ(glm::vec3(g[1][3]), glm::vec3(1, 0, 5));
}

TEST(SkeletonPoses, DefaultPoseSet) {
  const Scene s = load_ok(test::test_model("Fox.glb"));
  const std::vector<PoseSpec> poses = choose_poses(s, 0, PoseOptions{});
  ASSERT_EQ(poses.size(), 15u);
  EXPECT_EQ(poses[0].kind, PoseSpec::Kind::kBind);
  const Clip& clip = s.clips[0];
  for (int i = 1; i <= 8; ++i) {
    ASSERT_EQ(poses[size_t(i)].kind, PoseSpec::Kind::kFrame);
    EXPECT_EQ(poses[size_t(i)].clip, 0);
    EXPECT_NEAR(poses[size_t(i)].time, clip.start + (i - 0.5f) * (clip.end - clip.start) / 8.0f, 1e-5f);
  }
  for (int i = 9; i < 15; ++i) {
    ASSERT_EQ(poses[size_t(i)].kind, PoseSpec::Kind::kExtreme);
    EXPECT_EQ(poses[size_t(i)].joint, -1);
    EXPECT_NEAR(std::abs(poses[size_t(i)].angle), PoseOptions{}.extreme_degrees * kPi / 180.0f, 1e-6f);
  }
  EXPECT_EQ(poses[9].axis, 0);
  EXPECT_GT(poses[9].angle, 0.0f);
  EXPECT_LT(poses[10].angle, 0.0f);
  EXPECT_EQ(poses[14].axis, 2);
  const std::string line = describe_poses(s, poses);
  EXPECT_EQ(line.rfind("bind + 8 frames x 1 clip", 0), 0u) << line;
  EXPECT_NE(line.find("+ 6 extremes (15 deg) = 15 poses"), std::string::npos) << line;

  // Each pose keeps the mesh finite and about its size.
  const Box bind = bind_box(s, 0);
  for (const PoseSpec& p : poses) {
    const auto [box, moved] = pose_mesh(s, 0, pose_joint_matrices(s, 0, p));
    EXPECT_GT(box.diagonal(), 0.3f * bind.diagonal());
    EXPECT_LT(box.diagonal(), 3.0f * bind.diagonal());
    if (p.kind == PoseSpec::Kind::kBind) {
      EXPECT_LT(moved, 1e-5f * bind.diagonal());  // the mesh as stored
    } else if (p.kind == PoseSpec::Kind::kExtreme) {
      EXPECT_GT(moved, 0.0f);
    }
  }
}

TEST(SkeletonPoses, OptionsPerJointAndCap) {
  const Scene s = load_ok(test::test_model("Testwuson.glb"));
  PoseOptions options;
  options.extremes = -1;
  options.frames_per_clip = 4;
  std::vector<PoseSpec> poses = choose_poses(s, 0, options);
  // Wuson_Bind lasts an instant: one frame, not four copies of it.
  ASSERT_EQ(s.clips[2].start, s.clips[2].end);
  EXPECT_EQ(poses.size(), 1u + 4u + 4u + 1u + 6u * 37u);
  EXPECT_EQ(poses.back().joint, 36);
  EXPECT_EQ(describe_poses(s, poses), "bind + 9 frames over 3 clips + 222 extremes (15 deg, per joint) = 232 poses");

  options.extremes = 6;
  options.frames_per_clip = 10;
  options.max_poses = 12;  // bind + 6 extremes leave 5 of the 21 frames
  poses = choose_poses(s, 0, options);
  ASSERT_EQ(poses.size(), 12u);
  EXPECT_EQ(poses[0].kind, PoseSpec::Kind::kBind);
  std::vector<int> per_clip(3, 0);
  for (size_t i = 1; i < 6; ++i) {
    ASSERT_EQ(poses[i].kind, PoseSpec::Kind::kFrame);
    ++per_clip[size_t(poses[i].clip)];
  }
  for (int n : per_clip) EXPECT_GE(n, 1);  // thinned evenly: no clip loses all its frames
  EXPECT_EQ(poses[6].kind, PoseSpec::Kind::kExtreme);

  options.bind = false;
  options.frames_per_clip = 0;
  options.extremes = 0;
  poses = choose_poses(s, 0, options);
  ASSERT_EQ(poses.size(), 1u);  // never empty
  EXPECT_EQ(poses[0].kind, PoseSpec::Kind::kBind);
}

TEST(SkeletonPoses, StaticMeshesGetOnlyTheBindPose) {
  const Scene s = load_ok(std::string(PM_ASSIMP_MODELS) + "/glTF2/BoxTextured-glTF-Binary/BoxTextured.glb");
  ASSERT_EQ(s.primitives.at(0).skin, -1);
  const std::vector<PoseSpec> poses = choose_poses(s, -1, PoseOptions{});
  ASSERT_EQ(poses.size(), 1u);
  EXPECT_EQ(poses[0].kind, PoseSpec::Kind::kBind);
  EXPECT_EQ(describe_poses(s, poses), "bind = 1 pose");
}

TEST(SkeletonPoses, ExtremeAndFramePoseMatrices) {
  const Scene s = animated_chain();
  // Clip "idle" only scales node 2, which drives no joint: no frames come from it.
  const std::vector<PoseSpec> poses = choose_poses(s, 0, PoseOptions{});
  EXPECT_EQ(poses.size(), 1u + 8u + 6u);
  for (const PoseSpec& p : poses) EXPECT_TRUE(p.kind != PoseSpec::Kind::kFrame || p.clip == 0);

  JointSet js{};
  WeightSet ws{};
  js[0] = 1;
  ws[0] = 1.0f;
  const glm::vec3 x(2, 0, 0);  // bound to b, one unit past its origin
  PoseSpec every;
  every.kind = PoseSpec::Kind::kExtreme;
  every.axis = 2;
  every.angle = kPi / 2;
  // Both joints turn 90 deg about their own z: a sends b's origin to (0,1,0), b turns x on top.
  EXPECT_NEAR(glm::length(skin_point(pose_joint_matrices(s, 0, every), js, ws, 4, x) - glm::vec3(-1, 1, 0)), 0.0f, 1e-5f);
  PoseSpec root_only = every;
  root_only.joint = 0;
  EXPECT_NEAR(glm::length(skin_point(pose_joint_matrices(s, 0, root_only), js, ws, 4, x) - glm::vec3(0, 2, 0)), 0.0f,
              1e-5f);
  PoseSpec leaf_only = every;
  leaf_only.joint = 1;
  EXPECT_NEAR(glm::length(skin_point(pose_joint_matrices(s, 0, leaf_only), js, ws, 4, x) - glm::vec3(1, 1, 0)), 0.0f,
              1e-5f);

  PoseSpec bind;
  for (const glm::mat4& m : pose_joint_matrices(s, 0, bind)) EXPECT_EQ(m, glm::mat4(1.0f));
  PoseSpec frame;
  frame.kind = PoseSpec::Kind::kFrame;
  frame.clip = 0;
  frame.time = 0.5f;
  const std::vector<glm::mat4> want = joint_matrices(s, 0, global_transforms(s, sample_clip(s, 0, 0.5f)));
  EXPECT_EQ(pose_joint_matrices(s, 0, frame), want);
}

}  // namespace
}  // namespace pm
