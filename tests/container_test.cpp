// validate() on hand-made progressive meshes, and the container's write/load round trip.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>

#include <nlohmann/json.hpp>

#include "pm/build.h"
#include "pm/container.h"
#include "pm/gltf_import.h"
#include "pm/progressive_mesh.h"
#include "gltf_text.h"
#include "test_data.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace pm {
namespace {

constexpr uint32_t K = kNoParent;

// Two primitives. Primitive 0: a square 0..3 with centre wedge 4; the base has faces (0,1,2),
// (0,2,3) and split 0 splits wedge 4 off wedge 0: corners 0 and 3 go 0 -> 4, faces (4,0,1) and
// (4,3,0) appear. Primitive 1: a triangle 5,6,7 to which split 1 adds wedge 8 and face (5,7,8).
ProgressiveMesh hand_made() {
  ProgressiveMesh pm;
  pm.skin = 0;
  pm.primitives = {
      PmPrimitive{0, 0, -1, 0, 5, 4, 0, 4, 2, {}},
      PmPrimitive{0, 1, -1, 5, 4, 3, 4, 2, 1, {}},
  };
  pm.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5f, 0.5f, 0},
                  {2, 0, 0}, {3, 0, 0}, {3, 1, 0}, {2, 1, 0}};
  pm.normals.assign(9, glm::vec3(0, 0, 1));
  pm.influence_sets = 1;
  pm.joints.assign(9, JointSet{});
  WeightSet w{};
  w[0] = 0.25f;
  w[1] = 0.75f;
  pm.weights.assign(9, w);
  for (auto& j : pm.joints) j[1] = 1;
  pm.parent = {K, K, K, K, 0, K, K, K, 7};
  pm.base_indices = {0, 1, 2, 0, 2, 3, 5, 6, 7};
  pm.corner_offsets = {0, 2, 2};
  pm.corners = {{0, 0, 4}, {3, 0, 4}};
  pm.face_offsets = {0, 2, 3};
  pm.face_wedges = {4, 0, 1, 4, 3, 0, 5, 7, 8};
  pm.errors = {0.5f, 0.25f};
  return pm;
}

// validate() must fail with a message that mentions `field`.
void expect_invalid(const ProgressiveMesh& pm, const std::string& field) {
  auto r = validate(pm);
  ASSERT_FALSE(r.ok()) << "expected a complaint about " << field;
  EXPECT_NE(r.error().message.find(field), std::string::npos) << r.error().message;
}

TEST(ValidateTest, AcceptsHandMade) {
  auto r = validate(hand_made());
  EXPECT_TRUE(r.ok()) << r.error().message;
}

TEST(ValidateTest, CountsAndOwners) {
  ProgressiveMesh pm = hand_made();
  EXPECT_EQ(pm.face_count(), 6u);
  EXPECT_EQ(pm.base_face_count(), 3u);
  EXPECT_EQ(pm.vsplit_count(), 2u);
  EXPECT_EQ(pm.primitive_of_wedge(0), 0);
  EXPECT_EQ(pm.primitive_of_wedge(4), 0);
  EXPECT_EQ(pm.primitive_of_wedge(5), 1);
  EXPECT_EQ(pm.primitive_of_wedge(8), 1);
  EXPECT_EQ(pm.primitive_of_wedge(9), -1);
}

TEST(ValidateTest, LevelMeshWalksTheStream) {
  ProgressiveMesh pm = hand_made();
  LevelMesh base = level_mesh(pm, 0);
  EXPECT_EQ(base.active_faces, (std::vector<uint32_t>{2, 1}));
  EXPECT_EQ(std::vector<uint32_t>(base.indices.begin(), base.indices.begin() + 6), (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
  EXPECT_EQ(std::vector<uint32_t>(base.indices.begin() + 12, base.indices.begin() + 15), (std::vector<uint32_t>{5, 6, 7}));
  LevelMesh fine = level_mesh(pm, 2);
  EXPECT_EQ(fine.active_faces, (std::vector<uint32_t>{4, 2}));
  EXPECT_EQ(fine.indices, (std::vector<uint32_t>{4, 1, 2, 4, 2, 3, 4, 0, 1, 4, 3, 0, 5, 6, 7, 5, 7, 8}));
  EXPECT_EQ(level_mesh(pm, 99).indices, fine.indices);  // clamped to the finest level
}

// Each weight slot is named when it is bad: non-finite or negative in a used slot (influence_sets
// 1: slots 0..3), anything but zero past them; a zero of either sign is fine there.
TEST(ValidateTest, NamesTheBadWeightSlot) {
  auto message = [](float x, int slot) {
    ProgressiveMesh pm = hand_made();
    pm.weights[3][std::size_t(slot)] = x;
    auto r = validate(pm);
    return r ? std::string("valid") : r.error().message;
  };
  EXPECT_EQ(message(std::nanf(""), 2), "progressive mesh: weights[3][2]: nan (must be finite and >= 0)");
  EXPECT_EQ(message(-0.25f, 1), "progressive mesh: weights[3][1]: -0.25 (must be finite and >= 0)");
  EXPECT_EQ(message(std::numeric_limits<float>::infinity(), 9), "progressive mesh: weights[3][9]: inf (must be finite and >= 0)");
  EXPECT_EQ(message(0.5f, 4), "progressive mesh: weights[3][4]: 0.5 in a slot past influence_sets 1");
  EXPECT_EQ(message(-0.0f, 15), "valid");
  EXPECT_EQ(message(0.0f, 1), "progressive mesh: weights[3]: sum 0.25 (expected 1 within 1e-3)");
}

TEST(ValidateTest, RejectsOffsetPastEnd) {
  ProgressiveMesh pm = hand_made();
  pm.corner_offsets = {0, 3, 3};
  expect_invalid(pm, "corner_offsets");
  pm = hand_made();
  pm.face_offsets = {0, 2, 4};
  expect_invalid(pm, "face_offsets");
  pm = hand_made();
  pm.face_offsets = {0, 3, 2};  // decreasing
  expect_invalid(pm, "face_offsets[2]");
  pm = hand_made();
  pm.corner_offsets = {1, 2, 2};
  expect_invalid(pm, "corner_offsets[0]");
  pm = hand_made();
  pm.corner_offsets.pop_back();
  expect_invalid(pm, "corner_offsets");
}

TEST(ValidateTest, RejectsWedgeOutOfRange) {
  ProgressiveMesh pm = hand_made();
  pm.face_wedges[2] = 9;
  expect_invalid(pm, "face_wedges[2]");
  pm = hand_made();
  pm.base_indices[1] = 5;  // a primitive-1 wedge in a primitive-0 base face
  expect_invalid(pm, "base_indices[1]");
  pm = hand_made();
  pm.base_indices[8] = 1000;
  expect_invalid(pm, "base_indices[8]");
  pm = hand_made();
  pm.parent[4] = 9;
  expect_invalid(pm, "parent[4]");
  pm = hand_made();
  pm.corners[1].fine = 6;  // primitive 1's wedge in primitive 0's slot
  expect_invalid(pm, "corners[1].fine");
}

TEST(ValidateTest, RejectsFaceInTwoPrimitives) {
  ProgressiveMesh pm = hand_made();
  pm.face_wedges[5] = 6;  // face (4,3,6)
  expect_invalid(pm, "face_wedges[5]");
}

TEST(ValidateTest, RejectsSlotOverflow) {
  ProgressiveMesh pm = hand_made();
  pm.primitives[0].face_count = 3;  // split 0 adds two faces to a primitive with one free slot
  pm.primitives[1].face_begin = 3;
  pm.primitives[1].face_count = 3;
  expect_invalid(pm, "overflows primitive 0");
}

TEST(ValidateTest, RejectsPrimitiveNotFull) {
  ProgressiveMesh pm = hand_made();
  pm.primitives[1].face_count = 3;
  expect_invalid(pm, "primitives[1].face_count");
}

TEST(ValidateTest, RejectsCornerNotLive) {
  ProgressiveMesh pm = hand_made();
  pm.corners[1].corner = 6;  // slot 2 is only filled by split 0 itself
  expect_invalid(pm, "corners[1].corner");
  pm = hand_made();
  pm.corners[1].corner = 3 * 5;  // primitive 1's second slot, filled by split 1
  expect_invalid(pm, "corners[1].corner");
  pm = hand_made();
  pm.corners[1].corner = 3 * 6;  // past every slot
  expect_invalid(pm, "corners[1].corner");
}

TEST(ValidateTest, RejectsCornerNotHoldingCoarse) {
  ProgressiveMesh pm = hand_made();
  pm.corners[0].corner = 1;  // holds wedge 1, not 0
  expect_invalid(pm, "corners[0].coarse");
}

TEST(ValidateTest, RejectsBadErrors) {
  ProgressiveMesh pm = hand_made();
  pm.errors[1] = std::numeric_limits<float>::quiet_NaN();
  expect_invalid(pm, "errors[1]");
  pm = hand_made();
  pm.errors[0] = -1.0f;
  expect_invalid(pm, "errors[0]");
  pm = hand_made();
  pm.errors[0] = std::numeric_limits<float>::infinity();
  expect_invalid(pm, "errors[0]");
  pm = hand_made();
  pm.errors[1] = 0.75f;  // increasing
  expect_invalid(pm, "errors[1]");
}

TEST(ValidateTest, RejectsBadPrimitiveRanges) {
  ProgressiveMesh pm = hand_made();
  pm.primitives[1].wedge_begin = 4;
  expect_invalid(pm, "primitives[1].wedge_begin");
  pm = hand_made();
  pm.primitives[1].face_begin = 5;
  expect_invalid(pm, "primitives[1].face_begin");
  pm = hand_made();
  pm.primitives[0].base_wedges = 6;
  expect_invalid(pm, "primitives[0].base_wedges");
  pm = hand_made();
  pm.primitives[0].base_faces = 5;
  expect_invalid(pm, "primitives[0].base_faces");
  pm = hand_made();
  pm.positions.push_back({});
  expect_invalid(pm, "primitives");
  pm = hand_made();
  pm.primitives.clear();
  expect_invalid(pm, "primitives");
}

TEST(ValidateTest, RejectsBadWedgeArrays) {
  ProgressiveMesh pm = hand_made();
  pm.normals.pop_back();
  expect_invalid(pm, "normals");
  pm = hand_made();
  pm.uvs.resize(3);
  expect_invalid(pm, "uvs");
  pm = hand_made();
  pm.parent.pop_back();
  expect_invalid(pm, "parent");
  pm = hand_made();
  pm.joints.pop_back();
  expect_invalid(pm, "joints");
  pm = hand_made();
  pm.influence_sets = kMaxInfluenceSets + 1;
  expect_invalid(pm, "influence_sets");
  pm = hand_made();
  pm.weights[3][1] = 0.5f;
  expect_invalid(pm, "weights[3]");
  pm = hand_made();
  pm.weights[2][0] = std::numeric_limits<float>::quiet_NaN();
  expect_invalid(pm, "weights[2][0]");
  pm = hand_made();
  pm.weights[2][0] = -0.25f;
  pm.weights[2][1] = 1.25f;
  expect_invalid(pm, "weights[2][0]");
  pm = hand_made();
  pm.weights[2][5] = 0.25f;  // past influence_sets = 1
  pm.weights[2][1] = 0.5f;
  expect_invalid(pm, "weights[2][5]");
  pm = hand_made();
  pm.base_indices.pop_back();
  expect_invalid(pm, "base_indices");
  pm = hand_made();
  pm.face_wedges.pop_back();
  expect_invalid(pm, "face_wedges");
}

TEST(ValidateTest, StaticMeshWithoutSplitsIsValid) {
  ProgressiveMesh pm;
  pm.primitives = {PmPrimitive{0, 0, -1, 0, 3, 3, 0, 1, 1, {}}};
  pm.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  pm.parent = {K, K, K};
  pm.base_indices = {0, 1, 2};
  pm.corner_offsets = {0};
  pm.face_offsets = {0};
  auto r = validate(pm);
  EXPECT_TRUE(r.ok()) << r.error().message;
}

// ---- Containers -----------------------------------------------------------------------------

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_file(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
}

uint32_t u32_at(const std::string& s, std::size_t at) {
  uint32_t v;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

// A .glb split into its JSON and BIN chunks, and put back together.
struct Glb {
  json doc;
  std::string bin;
};

Glb split_glb(const std::string& bytes) {
  Glb g;
  EXPECT_GE(bytes.size(), 20u);
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  uint32_t json_length = u32_at(bytes, 12);
  g.doc = json::parse(bytes.substr(20, json_length));
  std::size_t bin_at = 20 + json_length;
  if (bin_at + 8 <= bytes.size()) g.bin = bytes.substr(bin_at + 8, u32_at(bytes, bin_at));
  return g;
}

std::string join_glb(const Glb& g) {
  std::string text = g.doc.dump();
  while (text.size() % 4) text += ' ';
  std::string bin = g.bin;
  while (bin.size() % 4) bin += '\0';
  auto put = [](std::string& s, uint32_t v) { s.append(reinterpret_cast<const char*>(&v), 4); };
  std::string out = "glTF";
  put(out, 2);
  put(out, uint32_t(12 + 8 + text.size() + (bin.empty() ? 0 : 8 + bin.size())));
  put(out, uint32_t(text.size()));
  put(out, 0x4E4F534A);
  out += text;
  if (!bin.empty()) {
    put(out, uint32_t(bin.size()));
    put(out, 0x004E4942);
    out += bin;
  }
  return out;
}

Scene load(const std::string& path) {
  auto scene = load_scene(path);
  if (!scene) {
    ADD_FAILURE() << scene.error().message;
    throw std::runtime_error(scene.error().message);
  }
  return std::move(*scene);
}

// A progressive mesh over the real wedges of every primitive skinned like scene.primitives[0]:
// all wedges are base wedges, the last (up to) three faces of each primitive come back one per
// split, and the first split of each primitive also restores corner 0 of its first face from a
// stand-in wedge. Exercises every stream field without the builder.
ProgressiveMesh synthetic_pm(const Scene& scene) {
  ProgressiveMesh pm;
  pm.skin = scene.primitives.at(0).skin;
  pm.influence_sets = scene.primitives[0].influence_sets;
  struct Split {
    std::vector<CornerChange> corners;
    std::vector<uint32_t> faces;
  };
  std::vector<Split> splits;
  for (const Primitive& src : scene.primitives) {
    if (src.skin != pm.skin || src.influence_sets != pm.influence_sets || src.indices.size() < 6) continue;
    if (!pm.primitives.empty() && (src.normals.empty() != pm.normals.empty() || src.uvs.empty() != pm.uvs.empty()))
      continue;
    PmPrimitive p;
    p.mesh = src.mesh;
    p.primitive = src.index;
    p.material = src.material;
    p.wedge_begin = uint32_t(pm.positions.size());
    p.wedge_count = p.base_wedges = uint32_t(src.positions.size());
    p.face_begin = uint32_t(pm.face_count());
    p.face_count = uint32_t(src.indices.size() / 3);
    const uint32_t added = std::min<uint32_t>(3, p.face_count - 1);
    p.base_faces = p.face_count - added;
    const uint32_t wb = p.wedge_begin;
    for (uint32_t f = 0; f < p.base_faces; ++f)
      for (int k = 0; k < 3; ++k) pm.base_indices.push_back(wb + src.indices[3 * f + k]);
    const uint32_t first_corner = uint32_t(pm.base_indices.size() - 3 * p.base_faces);
    const uint32_t original = pm.base_indices[first_corner];
    const uint32_t stand_in = wb + (src.indices[0] + 1) % p.wedge_count;
    pm.base_indices[first_corner] = stand_in;
    for (uint32_t j = 0; j < added; ++j) {
      Split s;
      if (j == 0) s.corners.push_back({3 * p.face_begin, stand_in, original});
      const uint32_t f = p.base_faces + j;
      for (int k = 0; k < 3; ++k) s.faces.push_back(wb + src.indices[3 * f + k]);
      splits.push_back(s);
    }
    pm.positions.insert(pm.positions.end(), src.positions.begin(), src.positions.end());
    pm.normals.insert(pm.normals.end(), src.normals.begin(), src.normals.end());
    pm.uvs.insert(pm.uvs.end(), src.uvs.begin(), src.uvs.end());
    for (std::size_t w = 0; w < src.positions.size() && pm.influence_sets > 0; ++w) {
      WeightSet weights = src.weights[w];
      float sum = 0.0f;
      for (float x : weights) sum += x;
      for (float& x : weights) x = sum > 0.0f ? x / sum : 0.0f;
      if (sum <= 0.0f) weights[0] = 1.0f;
      pm.joints.push_back(src.joints[w]);
      pm.weights.push_back(weights);
    }
    if (pm.primitives.empty()) {  // the first primitive's other attributes (later ones may differ)
      pm.attributes = src.attributes;
      p.has_attribute.assign(src.attributes.size(), 1);
    } else {
      p.has_attribute.assign(pm.attributes.size(), 0);
      for (VertexAttribute& a : pm.attributes) a.values.resize(a.values.size() + src.positions.size() * a.components, 0.0f);
    }
    pm.primitives.push_back(p);
  }
  for (std::size_t w = 0; w < pm.positions.size(); ++w) pm.parent.push_back(w % 5 == 0 ? kNoParent : uint32_t(w - 1));
  pm.corner_offsets = {0};
  pm.face_offsets = {0};
  for (std::size_t i = 0; i < splits.size(); ++i) {
    pm.corners.insert(pm.corners.end(), splits[i].corners.begin(), splits[i].corners.end());
    pm.face_wedges.insert(pm.face_wedges.end(), splits[i].faces.begin(), splits[i].faces.end());
    pm.corner_offsets.push_back(uint32_t(pm.corners.size()));
    pm.face_offsets.push_back(uint32_t(pm.face_wedges.size() / 3));
    pm.errors.push_back(1.0f / float(i + 1));
  }
  return pm;
}

BuildResult synthetic_result(const Scene& scene) {
  BuildResult result;
  result.domains.push_back(synthetic_pm(scene));
  auto valid = validate(result.domains[0]);
  EXPECT_TRUE(valid.ok()) << valid.error().message;
  PoseSpec bind;
  PoseSpec frame;
  frame.kind = PoseSpec::Kind::kFrame;
  frame.clip = 0;
  frame.time = 0.3f;
  PoseSpec extreme;
  extreme.kind = PoseSpec::Kind::kExtreme;
  extreme.joint = -1;
  extreme.axis = 2;
  extreme.angle = -0.5235988f;
  result.poses = {bind, frame, extreme};
  return result;
}

void expect_same_pm(const ProgressiveMesh& a, const ProgressiveMesh& b) {
  EXPECT_EQ(a.skin, b.skin);
  ASSERT_EQ(a.primitives.size(), b.primitives.size());
  for (std::size_t p = 0; p < a.primitives.size(); ++p) {
    const PmPrimitive &x = a.primitives[p], &y = b.primitives[p];
    EXPECT_EQ(x.mesh, y.mesh);
    EXPECT_EQ(x.primitive, y.primitive);
    EXPECT_EQ(x.material, y.material);
    EXPECT_EQ(x.wedge_begin, y.wedge_begin);
    EXPECT_EQ(x.wedge_count, y.wedge_count);
    EXPECT_EQ(x.base_wedges, y.base_wedges);
    EXPECT_EQ(x.face_begin, y.face_begin);
    EXPECT_EQ(x.face_count, y.face_count);
    EXPECT_EQ(x.base_faces, y.base_faces);
  }
  EXPECT_EQ(a.positions, b.positions);
  ASSERT_EQ(a.normals.size(), b.normals.size());
  for (std::size_t w = 0; w < a.normals.size(); ++w) {
    glm::vec3 n = a.normals[w];
    if (glm::length(n) > 1e-12f) {
      n = glm::normalize(n);
      EXPECT_LT(glm::length(n - b.normals[w]), 1e-5f) << "normal " << w;
    }
  }
  EXPECT_EQ(a.uvs, b.uvs);
  EXPECT_EQ(a.costs, b.costs);
  ASSERT_EQ(a.attributes.size(), b.attributes.size());
  for (std::size_t i = 0; i < a.attributes.size(); ++i) {
    EXPECT_EQ(a.attributes[i].name, b.attributes[i].name);
    EXPECT_EQ(a.attributes[i].target, b.attributes[i].target);
    EXPECT_EQ(a.attributes[i].values, b.attributes[i].values) << a.attributes[i].name;
  }
  EXPECT_EQ(a.influence_sets, b.influence_sets);
  ASSERT_EQ(a.weights.size(), b.weights.size());
  ASSERT_EQ(a.joints.size(), b.joints.size());
  for (std::size_t w = 0; w < a.weights.size(); ++w)
    for (int k = 0; k < kMaxInfluences; ++k) {
      EXPECT_NEAR(a.weights[w][k], b.weights[w][k], 2e-6f) << "weight " << w << "." << k;
      if (a.weights[w][k] > 0.0f) {
        EXPECT_EQ(a.joints[w][k], b.joints[w][k]) << "joint " << w << "." << k;
      }
    }
  EXPECT_EQ(a.parent, b.parent);
  EXPECT_EQ(a.base_indices, b.base_indices);
  EXPECT_EQ(a.corner_offsets, b.corner_offsets);
  ASSERT_EQ(a.corners.size(), b.corners.size());
  for (std::size_t c = 0; c < a.corners.size(); ++c) {
    EXPECT_EQ(a.corners[c].corner, b.corners[c].corner);
    EXPECT_EQ(a.corners[c].coarse, b.corners[c].coarse);
    EXPECT_EQ(a.corners[c].fine, b.corners[c].fine);
  }
  EXPECT_EQ(a.face_offsets, b.face_offsets);
  EXPECT_EQ(a.face_wedges, b.face_wedges);
  EXPECT_EQ(a.errors, b.errors);
}

void expect_same_poses(const std::vector<PoseSpec>& a, const std::vector<PoseSpec>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].kind, b[i].kind);
    EXPECT_EQ(a[i].clip, b[i].clip);
    EXPECT_EQ(a[i].time, b[i].time);
    EXPECT_EQ(a[i].joint, b[i].joint);
    EXPECT_EQ(a[i].axis, b[i].axis);
    EXPECT_EQ(a[i].angle, b[i].angle);
  }
}

void expect_validator_clean(const std::string& path) {
  std::string log;
  int rc = test::run_command("'" PM_SOURCE_DIR "/scripts/validate_gltf.sh' '" + path + "'", &log);
  EXPECT_EQ(rc, 0) << log;
  EXPECT_NE(log.find("\"numErrors\":0"), std::string::npos) << log;
}

Container expect_load(const std::string& path) {
  auto c = load_container(path);
  if (!c) {
    ADD_FAILURE() << c.error().message;
    throw std::runtime_error(c.error().message);
  }
  return std::move(*c);
}

// Edits the JSON of a written container, loads it from memory and expects an error mentioning
// `needle`.
void expect_rejected(const std::string& path, const std::function<void(Glb&)>& edit, const std::string& needle) {
  Glb g = split_glb(read_file(path));
  edit(g);
  std::string bytes = join_glb(g);
  auto c = load_container_from_memory(bytes.data(), bytes.size(), "edited.glb");
  ASSERT_FALSE(c.ok()) << "expected rejection mentioning " << needle;
  EXPECT_NE(c.error().message.find(needle), std::string::npos) << c.error().message;
}

json& ext_of(Glb& g) { return g.doc["extensions"]["SKELPM_progressive_mesh"]; }

class ContainerTest : public ::testing::Test {
 protected:
  // A written container of the synthetic PM over Fox (one primitive) or BCN_Epileptic (three).
  std::string written(const std::string& model, const std::string& name, Scene* scene_out = nullptr,
                      BuildResult* result_out = nullptr, const WriteOptions& options = {}) {
    Scene scene = load(test::test_model(model));
    BuildResult result = synthetic_result(scene);
    std::string path = test::temp_path(name);
    auto w = write_container(scene, result, path, options);
    EXPECT_TRUE(w.ok()) << w.error().message;
    if (scene_out) *scene_out = scene;
    if (result_out) *result_out = result;
    return path;
  }
};

TEST_F(ContainerTest, HandMadeRoundTripFox) {
  Scene scene;
  BuildResult result;
  std::string path = written("Fox.glb", "fox_synthetic.glb", &scene, &result);
  Container c = expect_load(path);
  ASSERT_EQ(c.domains.size(), 1u);
  expect_same_pm(result.domains[0], c.domains[0]);
  expect_same_poses(result.poses, c.training_poses);
  // Everything else of the scene survives: skeleton, skins, clips.
  EXPECT_EQ(c.scene.nodes.size(), scene.nodes.size());
  EXPECT_EQ(c.scene.skins.size(), scene.skins.size());
  ASSERT_EQ(c.scene.clips.size(), scene.clips.size());
  for (std::size_t i = 0; i < scene.clips.size(); ++i) EXPECT_EQ(c.scene.clips[i].channels.size(), scene.clips[i].channels.size());
  expect_validator_clean(path);
}

TEST_F(ContainerTest, HandMadeRoundTripThreePrimitives) {
  Scene scene;
  BuildResult result;
  std::string path = written("BCN_Epileptic.glb", "bcn_synthetic.glb", &scene, &result);
  ASSERT_GE(result.domains[0].primitives.size(), 2u);  // domain-global ids across primitives
  Container c = expect_load(path);
  ASSERT_EQ(c.domains.size(), 1u);
  expect_same_pm(result.domains[0], c.domains[0]);
  expect_validator_clean(path);
}

TEST_F(ContainerTest, GltfOutputRoundTrips) {
  Scene scene = load(test::test_model("Fox.glb"));
  BuildResult result = synthetic_result(scene);
  std::string path = test::temp_path("fox_synthetic.gltf");
  auto w = write_container(scene, result, path);
  ASSERT_TRUE(w.ok()) << w.error().message;
  EXPECT_EQ(read_file(path).substr(0, 1), "{");  // text glTF, buffer embedded
  Container c = expect_load(path);
  ASSERT_EQ(c.domains.size(), 1u);
  expect_same_pm(result.domains[0], c.domains[0]);
  expect_validator_clean(path);
}

TEST_F(ContainerTest, ExtensionIsUsedNotRequired) {
  Glb g = split_glb(read_file(written("Fox.glb", "fox_ext.glb")));
  auto used = g.doc["extensionsUsed"];
  EXPECT_NE(std::find(used.begin(), used.end(), "SKELPM_progressive_mesh"), used.end());
  if (g.doc.contains("extensionsRequired")) {
    auto req = g.doc["extensionsRequired"];
    EXPECT_EQ(std::find(req.begin(), req.end(), "SKELPM_progressive_mesh"), req.end());
  }
  EXPECT_EQ(ext_of(g)["version"], "2.0");
  EXPECT_EQ(g.doc["buffers"].size(), 1u);
}

TEST_F(ContainerTest, RejectsUnknownMajorVersion) {
  std::string path = written("Fox.glb", "fox_version.glb");
  expect_rejected(path, [](Glb& g) { ext_of(g)["version"] = "4.0"; },
                  "unsupported SKELPM_progressive_mesh version 4.0 (this reader supports 1.x to 3.x)");
  expect_rejected(path, [](Glb& g) { ext_of(g)["version"] = "0.9"; },
                  "unsupported SKELPM_progressive_mesh version 0.9 (this reader supports 1.x to 3.x)");
  // 2.x arrays under a 3.0 version: the streamable layout's stream is missing.
  expect_rejected(path, [](Glb& g) { ext_of(g)["version"] = "3.0"; }, "SKELPM_progressive_mesh.stream: missing");
  expect_rejected(path, [](Glb& g) { ext_of(g)["version"] = "one"; }, "version");
  // A newer minor version only adds optional fields: accepted.
  Glb g = split_glb(read_file(path));
  ext_of(g)["version"] = "2.7";
  ext_of(g)["someFutureField"] = 3;
  std::string bytes = join_glb(g);
  auto c = load_container_from_memory(bytes.data(), bytes.size(), "minor.glb");
  EXPECT_TRUE(c.ok()) << c.error().message;
}

// 2.3's per-split costs: written (and the version with them), read back, checked; a file
// without them (2.1 and before) still loads, and its domains then have none.
TEST_F(ContainerTest, SplitCostsRoundTripAndAreOptional) {
  Scene scene = load(test::test_model("Fox.glb"));
  BuildResult result = synthetic_result(scene);
  ProgressiveMesh& pm = result.domains[0];
  ASSERT_GT(pm.vsplit_count(), 2u);
  for (std::size_t i = 0; i < pm.vsplit_count(); ++i) pm.costs.push_back(float(pm.vsplit_count() - i) * 0.25f);
  const std::string path = test::temp_path("fox_costs.glb");
  auto w = write_container(scene, result, path);
  ASSERT_TRUE(w.ok()) << w.error().message;
  Container c = expect_load(path);
  expect_same_pm(pm, c.domains[0]);
  Glb g = split_glb(read_file(path));
  EXPECT_EQ(ext_of(g)["version"], "2.3");
  ext_of(g)["domains"][0].erase("costs");
  ext_of(g)["version"] = "2.2";
  const std::string bytes = join_glb(g);
  auto old = load_container_from_memory(bytes.data(), bytes.size(), "old.glb");
  ASSERT_TRUE(old.ok()) << old.error().message;
  EXPECT_TRUE(old->domains[0].costs.empty());
  EXPECT_EQ(old->domains[0].errors, pm.errors);
  // Costs that are short, rising or not a number are refused.
  expect_rejected(path, [](Glb& e) {
    int v = ext_of(e)["domains"][0]["costs"];
    e.doc["bufferViews"][v]["byteLength"] = int(e.doc["bufferViews"][v]["byteLength"]) - 4;
  }, "domains[0].costs: bufferView");
  expect_rejected(path, [](Glb& e) {
    int v = ext_of(e)["domains"][0]["costs"];
    std::size_t at = e.doc["bufferViews"][v].value("byteOffset", 0);
    const float big = 1e30f;
    std::memcpy(&e.bin[at + 4], &big, 4);
  }, "costs[1]");
  expect_rejected(path, [](Glb& e) {
    int v = ext_of(e)["domains"][0]["costs"];
    std::size_t at = e.doc["bufferViews"][v].value("byteOffset", 0);
    for (std::size_t i = 0; i < 4; ++i) e.bin[at + i] = char(0xff);
  }, "costs[0]");
}

TEST_F(ContainerTest, RejectsMissingOrOutOfRangeFields) {
  std::string path = written("Fox.glb", "fox_fields.glb");
  expect_rejected(path, [](Glb& g) { g.doc["extensions"].erase("SKELPM_progressive_mesh"); }, "SKELPM_progressive_mesh");
  expect_rejected(path, [](Glb& g) { ext_of(g)["domains"][0].erase("errors"); }, "domains[0].errors: missing");
  expect_rejected(path, [](Glb& g) { ext_of(g)["domains"][0].erase("vsplitCount"); }, "domains[0].vsplitCount: missing");
  expect_rejected(path, [](Glb& g) { ext_of(g)["domains"][0]["corners"] = 9999; },
                  "SKELPM_progressive_mesh.domains[0].corners: bufferView 9999 out of range");
  expect_rejected(path, [](Glb& g) { ext_of(g)["domains"][0]["faces"] = -1; }, "domains[0].faces");
  expect_rejected(path, [](Glb& g) { ext_of(g)["domains"][0]["primitives"][0]["mesh"] = 999; },
                  "domains[0].primitives[0].mesh");
  expect_rejected(path, [](Glb& g) { ext_of(g)["domains"][0]["primitives"][0]["primitive"] = 7; },
                  "domains[0].primitives[0].primitive");
  expect_rejected(path, [](Glb& g) { ext_of(g)["domains"][0]["primitives"][0]["baseFaces"] = 1 << 30; },
                  "domains[0].primitives[0].baseFaces");
  expect_rejected(path, [](Glb& g) { ext_of(g)["domains"][0]["vsplitCount"] = 1; }, "domains[0].cornerOffsets");
  expect_rejected(path, [](Glb& g) { ext_of(g)["domains"][0]["skin"] = 5; }, "domains[0].skin");
  expect_rejected(path, [](Glb& g) { ext_of(g)["domains"][0]["influenceSets"] = 2; }, "domains[0].primitives[0]");
  expect_rejected(path, [](Glb& g) { ext_of(g)["poses"][1]["clip"] = 40; }, "poses[1].clip");
  expect_rejected(path, [](Glb& g) { ext_of(g)["poses"][0]["kind"] = "dance"; }, "poses[0].kind");
}

TEST_F(ContainerTest, RejectsTruncatedOrGarbageStreams) {
  std::string path = written("Fox.glb", "fox_garbage.glb");
  // A bufferView one value short.
  expect_rejected(path, [](Glb& g) {
    int v = ext_of(g)["domains"][0]["faces"];
    g.doc["bufferViews"][v]["byteLength"] = int(g.doc["bufferViews"][v]["byteLength"]) - 4;
  }, "domains[0].faces: bufferView");
  // A bufferView that runs past the buffer.
  expect_rejected(path, [](Glb& g) {
    int v = ext_of(g)["domains"][0]["parents"];
    g.doc["bufferViews"][v]["byteOffset"] = g.bin.size();
  }, "domains[0].parents");
  // Garbage in the corner records: out-of-range corners and wedges.
  expect_rejected(path, [](Glb& g) {
    int v = ext_of(g)["domains"][0]["corners"];
    std::size_t at = g.doc["bufferViews"][v].value("byteOffset", 0), n = g.doc["bufferViews"][v]["byteLength"];
    for (std::size_t i = 0; i < n; ++i) g.bin[at + i] = char(0xab);
  }, "corners[0]");
  // Garbage in the errors: NaN.
  expect_rejected(path, [](Glb& g) {
    int v = ext_of(g)["domains"][0]["errors"];
    std::size_t at = g.doc["bufferViews"][v].value("byteOffset", 0);
    for (std::size_t i = 0; i < 4; ++i) g.bin[at + i] = char(0xff);
  }, "errors[0]");
  // Offsets that disagree with the record counts.
  expect_rejected(path, [](Glb& g) {
    int v = ext_of(g)["domains"][0]["faceOffsets"];
    std::size_t at = g.doc["bufferViews"][v].value("byteOffset", 0);
    g.bin[at + 4] = char(0x7f);  // faceOffsets[1] far past the face count
  }, "face");
  // A truncated file.
  std::string bytes = read_file(path);
  auto c = load_container_from_memory(bytes.data(), bytes.size() / 2, "half.glb");
  EXPECT_FALSE(c.ok());
}

TEST_F(ContainerTest, RejectsPlainGltf) {
  auto c = load_container(test::test_model("Fox.glb"));
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().message.find("SKELPM_progressive_mesh"), std::string::npos) << c.error().message;
}

TEST_F(ContainerTest, RejectsIndicesThatAreNotTheFinestLevel) {
  Scene scene = load(test::test_model("Fox.glb"));
  BuildResult result = synthetic_result(scene);
  std::string path = test::temp_path("fox_indices.glb");
  ASSERT_TRUE(write_container(scene, result, path).ok());
  // Swap two corners of the last face in the primitive's index accessor.
  Glb g = split_glb(read_file(path));
  int mesh = ext_of(g)["domains"][0]["primitives"][0]["mesh"], prim = ext_of(g)["domains"][0]["primitives"][0]["primitive"];
  int acc = g.doc["meshes"][mesh]["primitives"][prim]["indices"];
  int view = g.doc["accessors"][acc]["bufferView"];
  ASSERT_EQ(g.doc["accessors"][acc]["componentType"], 5123);
  std::size_t at = g.doc["bufferViews"][view].value("byteOffset", 0) + g.doc["accessors"][acc].value("byteOffset", 0);
  std::size_t count = g.doc["accessors"][acc]["count"];
  std::swap(g.bin[at + 2 * (count - 1)], g.bin[at + 2 * (count - 2)]);
  std::swap(g.bin[at + 2 * (count - 1) + 1], g.bin[at + 2 * (count - 2) + 1]);
  std::string bytes = join_glb(g);
  auto c = load_container_from_memory(bytes.data(), bytes.size(), "swapped.glb");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().message.find("finest level"), std::string::npos) << c.error().message;
}

TEST_F(ContainerTest, NoFileLeftOnFailure) {
  Scene scene = load(test::test_model("Fox.glb"));
  BuildResult result = synthetic_result(scene);
  // Unwritable: the folder does not exist, or a file stands where the folder should be.
  std::string dir = test::temp_path("not_a_dir");
  write_file(dir, "x");
  for (const std::string& path : {std::string(PM_TEST_TMP) + "/no/such/folder/out.glb", dir + "/out.glb"}) {
    auto w = write_container(scene, result, path);
    EXPECT_FALSE(w.ok()) << path;
    EXPECT_FALSE(fs::exists(path));
  }
  // A failure after an earlier success leaves the earlier file intact and no temporary beside it.
  fs::path folder = test::temp_path("atomic");
  fs::create_directories(folder);
  std::string path = (folder / "out.glb").string();
  ASSERT_TRUE(write_container(scene, result, path).ok());
  const std::string before = read_file(path);
  WriteOptions bad;
  bad.lods = {2.0f};
  EXPECT_FALSE(write_container(scene, result, path, bad).ok());
  BuildResult broken = result;
  broken.domains[0].errors[0] = std::numeric_limits<float>::quiet_NaN();
  auto w = write_container(scene, broken, path);
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.error().message.find("errors[0]"), std::string::npos) << w.error().message;
  EXPECT_FALSE(write_single_level(scene, result, {}, path).ok());  // one level per domain needed
  EXPECT_EQ(read_file(path), before);
  // The target is a folder: the rename fails, the temporary goes.
  std::string folder_target = (folder / "sub.glb").string();
  fs::create_directories(folder_target);
  EXPECT_FALSE(write_container(scene, result, folder_target).ok());
  std::size_t entries = 0;
  for (const auto& e : fs::directory_iterator(folder)) {
    ++entries;
    EXPECT_EQ(e.path().string().find(".tmp-"), std::string::npos) << e.path();
  }
  EXPECT_EQ(entries, 2u);
}

TEST_F(ContainerTest, LodsWriteMsftLod) {
  WriteOptions options;
  options.lods = {0.25f, 0.5f};
  Scene scene;
  BuildResult result;
  std::string path = written("Fox.glb", "fox_lods.glb", &scene, &result, options);
  expect_validator_clean(path);
  Glb g = split_glb(read_file(path));
  auto used = g.doc["extensionsUsed"];
  EXPECT_NE(std::find(used.begin(), used.end(), "MSFT_lod"), used.end());
  int mesh = ext_of(g)["domains"][0]["primitives"][0]["mesh"];
  int with_lod = 0;
  for (auto& node : g.doc["nodes"]) {
    if (node.value("mesh", -1) != mesh) continue;
    ++with_lod;
    ASSERT_TRUE(node.contains("extensions") && node["extensions"].contains("MSFT_lod")) << node.dump();
    auto ids = node["extensions"]["MSFT_lod"]["ids"];
    ASSERT_EQ(ids.size(), 2u);
    EXPECT_EQ(node["extras"]["MSFT_screencoverage"].size(), 3u);
    for (int id : ids) {
      auto& lod = g.doc["nodes"][id];
      EXPECT_EQ(lod.value("skin", -1), node.value("skin", -1));
      EXPECT_NE(lod.value("mesh", -1), mesh);
    }
  }
  EXPECT_GE(with_lod, 1);
  // The container part still loads and matches.
  Container c = expect_load(path);
  expect_same_pm(result.domains[0], c.domains[0]);
}

TEST_F(ContainerTest, SingleLevelIsPlainGltf) {
  Scene scene = load(test::test_model("BCN_Epileptic.glb"));
  BuildResult result = synthetic_result(scene);
  std::string path = test::temp_path("bcn_level0.glb");
  auto w = write_single_level(scene, result, {0}, path);
  ASSERT_TRUE(w.ok()) << w.error().message;
  expect_validator_clean(path);
  Glb g = split_glb(read_file(path));
  EXPECT_FALSE(g.doc.contains("extensions") && g.doc["extensions"].contains("SKELPM_progressive_mesh"));
  Scene level = load(path);
  const ProgressiveMesh& pm = result.domains[0];
  for (const PmPrimitive& p : pm.primitives) {
    const Primitive* got = nullptr;
    for (const Primitive& q : level.primitives)
      if (q.mesh == p.mesh && q.index == p.primitive) got = &q;
    ASSERT_NE(got, nullptr);
    EXPECT_EQ(got->indices.size(), 3u * p.base_faces);
    EXPECT_LE(got->positions.size(), p.wedge_count);
    EXPECT_EQ(got->skin, pm.skin);
  }
  EXPECT_FALSE(load_container(path).ok());  // no extension: not a container
}

using test::base64;

// A static quad with attributes besides position, normal and TEXCOORD_0 (TANGENT, COLOR_0,
// TEXCOORD_1), a morph target animated by a weights channel, and an animation that animates only
// those weights.
std::string morphing_quad_gltf() {
  std::string bin;
  json views = json::array(), accessors = json::array();
  auto add = [&](const auto& values, int component, const char* type, std::size_t count, json extra = json::object()) {
    while (bin.size() % 4) bin += '\0';
    views.push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", values.size() * sizeof(values[0])}});
    bin.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(values[0]));
    json a = {{"bufferView", views.size() - 1}, {"componentType", component}, {"type", type}, {"count", count}};
    a.update(extra);
    accessors.push_back(a);
    return int(accessors.size() - 1);
  };
  const int kFloat = 5126;
  int pos = add(std::vector<float>{0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, kFloat, "VEC3", 4,
                {{"min", {0, 0, 0}}, {"max", {1, 1, 0}}});
  int nrm = add(std::vector<float>{0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, kFloat, "VEC3", 4);
  int tan = add(std::vector<float>{1, 0, 0, 1, 1, 0, 0, 1, 1, 0, 0, -1, 1, 0, 0, -1}, kFloat, "VEC4", 4);
  int col = add(std::vector<float>(16, 0.5f), kFloat, "VEC4", 4);
  int uv0 = add(std::vector<float>{0, 0, 1, 0, 1, 1, 0, 1}, kFloat, "VEC2", 4);
  int uv1 = add(std::vector<float>{0, 0, 1, 0, 1, 1, 0, 1}, kFloat, "VEC2", 4);
  int idx = add(std::vector<uint16_t>{0, 1, 2, 0, 2, 3}, 5123, "SCALAR", 6);
  int dpos = add(std::vector<float>{0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, kFloat, "VEC3", 4,
                 {{"min", {0, 0, 1}}, {"max", {0, 0, 1}}});
  int times = add(std::vector<float>{0, 1}, kFloat, "SCALAR", 2, {{"min", {0}}, {"max", {1}}});
  int wts = add(std::vector<float>{0, 1}, kFloat, "SCALAR", 2);
  int moves = add(std::vector<float>{0, 0, 0, 1, 0, 0}, kFloat, "VEC3", 2);
  json doc = {
      {"asset", {{"version", "2.0"}}},
      {"buffers", {{{"byteLength", bin.size()}, {"uri", "data:application/octet-stream;base64," + base64(bin)}}}},
      {"bufferViews", views},
      {"accessors", accessors},
      {"meshes",
       {{{"weights", {0.5}},
         {"primitives",
          {{{"attributes",
             {{"POSITION", pos}, {"NORMAL", nrm}, {"TANGENT", tan}, {"COLOR_0", col}, {"TEXCOORD_0", uv0}, {"TEXCOORD_1", uv1}}},
            {"indices", idx},
            {"targets", {{{"POSITION", dpos}}}}}}}}}},
      {"nodes", {{{"mesh", 0}, {"weights", {0.25}}}, {{"translation", {0, 0, 0}}}}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0, 1}}}}},
      {"animations",
       {{{"samplers", {{{"input", times}, {"output", wts}}, {{"input", times}, {"output", moves}}}},
         {"channels",
          {{{"sampler", 0}, {"target", {{"node", 0}, {"path", "weights"}}}},
           {{"sampler", 1}, {"target", {{"node", 1}, {"path", "translation"}}}}}}},
        {{"samplers", {{{"input", times}, {"output", wts}}}},
         {"channels", {{{"sampler", 0}, {"target", {{"node", 0}, {"path", "weights"}}}}}}}}},
  };
  return doc.dump();
}

TEST_F(ContainerTest, KeepsAttributesAndMorphTargetsOfRewrittenPrimitives) {
  const std::string text = morphing_quad_gltf();
  auto scene = load_scene_from_memory(text.data(), text.size(), "quad.gltf");
  ASSERT_TRUE(scene.ok()) << scene.error().message;
  BuildResult result;
  result.domains.push_back(synthetic_pm(*scene));
  ASSERT_EQ(result.domains[0].skin, -1);
  ASSERT_EQ(result.domains[0].vsplit_count(), 1u);
  ASSERT_EQ(result.domains[0].attributes.size(), 4u);  // COLOR_0, TANGENT, TEXCOORD_1, target 0 POSITION
  std::string path = test::temp_path("quad.glb");
  auto w = write_container(*scene, result, path);
  ASSERT_TRUE(w.ok()) << w.error().message;
  expect_validator_clean(path);
  Glb g = split_glb(read_file(path));
  json& prim = g.doc["meshes"][0]["primitives"][0];
  std::vector<std::string> attributes;
  for (auto& [name, a] : prim["attributes"].items()) attributes.push_back(name);
  EXPECT_EQ(attributes, (std::vector<std::string>{"COLOR_0", "NORMAL", "POSITION", "TANGENT", "TEXCOORD_0", "TEXCOORD_1"}));
  ASSERT_EQ(prim["targets"].size(), 1u);
  EXPECT_TRUE(prim["targets"][0].contains("POSITION"));
  EXPECT_EQ(g.doc["meshes"][0]["weights"], json::array({0.5}));
  EXPECT_EQ(g.doc["nodes"][0]["weights"], json::array({0.25}));
  // Both animations keep their channels, weights included.
  ASSERT_EQ(g.doc["animations"].size(), 2u);
  ASSERT_EQ(g.doc["animations"][0]["channels"].size(), 2u);
  EXPECT_EQ(g.doc["animations"][1]["channels"][0]["target"]["path"], "weights");
  // No accessor is renumbered: the eleven keep their slots, the new primitive's eight are appended.
  // Old vertex data is dropped: the eight the rewritten primitive used are stand-ins without data,
  // the three animation accessors keep theirs.
  ASSERT_EQ(g.doc["accessors"].size(), 11u + 8u);
  for (int a = 0; a < 11; ++a)
    EXPECT_EQ(g.doc["accessors"][a].contains("bufferView"), a >= 8) << "accessor " << a;
  for (auto& [name, a] : prim["attributes"].items()) EXPECT_GE(a.get<int>(), 11) << name;
  Container c = expect_load(path);
  ASSERT_EQ(c.domains.size(), 1u);
  expect_same_pm(result.domains[0], c.domains[0]);
}

// ---- With the builder -----------------------------------------------------------------------

BuildResult build(const Scene& scene) {
  auto r = build_progressive_meshes(scene, BuildOptions{});
  if (!r) {
    ADD_FAILURE() << r.error().message;
    throw std::runtime_error(r.error().message);
  }
  return std::move(*r);
}

TEST_F(ContainerTest, BuiltRoundTrip) {
  for (const std::string& model :
       {test::test_model("Fox.glb"), test::test_model("BCN_Epileptic.glb"), test::asset("hand.glb")}) {
    SCOPED_TRACE(model);
    Scene scene = load(model);
    BuildResult result = build(scene);
    std::string path = test::temp_path("built_" + fs::path(model).filename().string());
    auto w = write_container(scene, result, path);
    ASSERT_TRUE(w.ok()) << w.error().message;
    expect_validator_clean(path);
    Container c = expect_load(path);
    ASSERT_EQ(c.domains.size(), result.domains.size());
    for (std::size_t d = 0; d < c.domains.size(); ++d) expect_same_pm(result.domains[d], c.domains[d]);
    expect_same_poses(result.poses, c.training_poses);
  }
}

TEST_F(ContainerTest, BuiltLodsPickTheSmallestLevelAboveEachFraction) {
  Scene scene = load(test::test_model("Fox.glb"));
  BuildResult result = build(scene);
  WriteOptions options;
  options.lods = {0.5f, 0.25f, 0.1f};
  std::string path = test::temp_path("built_fox_lods.glb");
  auto w = write_container(scene, result, path, options);
  ASSERT_TRUE(w.ok()) << w.error().message;
  expect_validator_clean(path);
  Glb g = split_glb(read_file(path));
  const ProgressiveMesh& pm = result.domains.at(0);
  const std::size_t finest = pm.face_count();
  int mesh = pm.primitives[0].mesh;
  for (auto& node : g.doc["nodes"]) {
    if (node.value("mesh", -1) != mesh) continue;
    auto ids = node["extensions"]["MSFT_lod"]["ids"];
    ASSERT_EQ(ids.size(), 3u);
    for (std::size_t k = 0; k < ids.size(); ++k) {
      int lod_mesh = g.doc["nodes"][int(ids[k])]["mesh"];
      std::size_t triangles = 0;
      for (auto& prim : g.doc["meshes"][lod_mesh]["primitives"]) triangles += std::size_t(g.doc["accessors"][int(prim["indices"])]["count"]) / 3;
      const double target = options.lods[k] * double(finest);
      EXPECT_GE(double(triangles), target);
      // One split fewer would fall below the fraction (or it is the base mesh).
      std::size_t level = 0;
      while (level < pm.vsplit_count() && pm.base_face_count() + pm.face_offsets[level] < target) ++level;
      EXPECT_EQ(triangles, pm.base_face_count() + pm.face_offsets[level]);
    }
  }
}

}  // namespace
}  // namespace pm
