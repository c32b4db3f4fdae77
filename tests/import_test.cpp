#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>

#include "gltf_text.h"
#include "../pm/gltf/src/source_document.h"
#include "pm/gltf_import.h"
#include "test_data.h"

namespace pm {
namespace {

using test::GltfText;

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Debian assimp-testmodels ships hostile and odd glTF files under glTF2/.
std::string assimp_gltf(const std::string& rel) {
  const std::string path = std::string(PM_ASSIMP_MODELS) + "/glTF2/" + rel;
  if (!std::filesystem::exists(path)) {
    ADD_FAILURE() << "missing test data: " << path << " (install Debian assimp-testmodels)";
    throw std::runtime_error("missing test data: " + path);
  }
  return path;
}

Scene load_ok(const std::string& path) {
  Expected<Scene> s = load_scene(path);
  if (!s) throw std::runtime_error("load failed: " + s.error().message);
  return std::move(*s);
}

size_t triangles(const Scene& s) {
  size_t n = 0;
  for (const Primitive& p : s.primitives) n += p.indices.size() / 3;
  return n;
}

// Every imported primitive keeps the invariants the builder relies on.
void expect_consistent(const Scene& s) {
  for (const Primitive& p : s.primitives) {
    const size_t n = p.positions.size();
    EXPECT_EQ(p.indices.size() % 3, 0u);
    for (uint32_t i : p.indices) ASSERT_LT(i, n);
    EXPECT_TRUE(p.normals.empty() || p.normals.size() == n);
    EXPECT_TRUE(p.uvs.empty() || p.uvs.size() == n);
    if (p.skin < 0) {
      EXPECT_EQ(p.influence_sets, 0);
      continue;
    }
    ASSERT_LT(size_t(p.skin), s.skins.size());
    EXPECT_GE(p.influence_sets, 1);
    ASSERT_EQ(p.joints.size(), n);
    ASSERT_EQ(p.weights.size(), n);
    const size_t joint_count = s.skins[size_t(p.skin)].joints.size();
    for (size_t v = 0; v < n; ++v) {
      float sum = 0.0f;
      for (int k = 0; k < kMaxInfluences; ++k) {
        ASSERT_LT(p.joints[v][k], joint_count);
        ASSERT_GE(p.weights[v][k], 0.0f);
        sum += p.weights[v][k];
      }
      ASSERT_GT(sum, 0.0f);
    }
  }
}

TEST(Import, Fox) {
  const std::string path = test::test_model("Fox.glb");
  Scene s = load_ok(path);
  ASSERT_EQ(s.primitives.size(), 1u);
  const Primitive& p = s.primitives[0];
  EXPECT_EQ(p.positions.size(), 1728u);
  EXPECT_EQ(p.indices.size(), 3u * 576u);
  EXPECT_EQ(p.normals.size(), 1728u);
  EXPECT_EQ(p.uvs.size(), 1728u);
  EXPECT_EQ(p.skin, 0);
  EXPECT_EQ(p.node, 24);
  EXPECT_EQ(p.influence_sets, 1);
  ASSERT_EQ(s.skins.size(), 1u);
  EXPECT_EQ(s.skins[0].joints.size(), 23u);
  EXPECT_EQ(s.skins[0].inverse_bind.size(), 23u);
  ASSERT_EQ(s.clips.size(), 1u);
  EXPECT_FALSE(s.clips[0].channels.empty());
  EXPECT_LT(s.clips[0].start, s.clips[0].end);
  EXPECT_EQ(s.nodes.size(), 25u);
  EXPECT_EQ(s.roots.size(), 2u);
  for (int r : s.roots) EXPECT_EQ(s.nodes[size_t(r)].parent, -1);
  ASSERT_TRUE(s.source);
  EXPECT_EQ(s.source->path, path);
  EXPECT_EQ(s.source->model.meshes.size(), 1u);
  EXPECT_EQ(s.source->model.images.size(), 1u);  // kept in its bufferView, undecoded
  expect_consistent(s);
}

TEST(Import, BcnEpilepticPrimitivesShareTheSkin) {
  Scene s = load_ok(test::test_model("BCN_Epileptic.glb"));
  ASSERT_EQ(s.primitives.size(), 3u);
  EXPECT_EQ(triangles(s), 5126u);
  ASSERT_EQ(s.skins.size(), 1u);
  EXPECT_EQ(s.skins[0].joints.size(), 54u);
  for (const Primitive& p : s.primitives) EXPECT_EQ(p.skin, 0);
  EXPECT_EQ(s.clips.size(), 1u);
  EXPECT_EQ(s.clips[0].name, "Epileptisch");
  expect_consistent(s);
}

TEST(Import, TestwusonClips) {
  Scene s = load_ok(test::test_model("Testwuson.glb"));
  EXPECT_EQ(triangles(s), 3732u);
  EXPECT_EQ(s.skins.at(0).joints.size(), 37u);
  ASSERT_EQ(s.clips.size(), 3u);
  EXPECT_EQ(s.clips[0].name, "Wuson_Run");
  EXPECT_EQ(s.clips[1].name, "Wuson_Walk");
  EXPECT_EQ(s.clips[2].name, "Wuson_Bind");
  for (const Clip& c : s.clips) {
    EXPECT_LE(c.start, c.end);
    for (const Channel& ch : c.channels) {
      ASSERT_FALSE(ch.times.empty());
      EXPECT_GE(ch.times.front(), c.start);
      EXPECT_LE(ch.times.back(), c.end);
      EXPECT_TRUE(std::is_sorted(ch.times.begin(), ch.times.end()));
    }
  }
  expect_consistent(s);
}

TEST(Import, AssimpConversionsOfOtherFormats) {
  // Other skinned sources through assimp's glTF exporter (the same path as the shared models).
  Scene fbx = load_ok(test::assimp_model("FBX/animation_with_skeleton.fbx"));
  EXPECT_FALSE(fbx.primitives.empty());
  EXPECT_FALSE(fbx.skins.empty());
  expect_consistent(fbx);
  Scene smd = load_ok(test::assimp_model("SMD/WusonSMD.smd"));
  EXPECT_GT(triangles(smd), 0u);
  expect_consistent(smd);
}

TEST(Import, KhronosSimpleSkin) {
  Scene s = load_ok(assimp_gltf("simple_skin/simple_skin.gltf"));
  ASSERT_EQ(s.primitives.size(), 1u);
  EXPECT_EQ(s.primitives[0].positions.size(), 10u);
  EXPECT_EQ(triangles(s), 8u);
  EXPECT_EQ(s.primitives[0].skin, 0);
  EXPECT_EQ(s.skins.at(0).joints, (std::vector<int>{1, 2}));
  ASSERT_EQ(s.clips.size(), 1u);
  EXPECT_EQ(s.clips[0].channels.at(0).path, AnimPath::kRotation);
  expect_consistent(s);
}

// Asset Generator Mesh_PrimitiveMode: one square drawn in each mode, indexed (07..15) or not.
TEST(Import, PrimitiveModes) {
  auto mode_file = [](int i) {
    char name[128];
    std::snprintf(name, sizeof name, "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_%02d.gltf", i);
    return assimp_gltf(name);
  };
  for (int i : {0, 1, 2, 3, 7, 8, 9, 10}) {  // points and lines
    Scene s = load_ok(mode_file(i));
    EXPECT_TRUE(s.primitives.empty()) << i;
    EXPECT_FALSE(s.warnings.empty()) << i;
  }
  for (int i : {4, 5, 6, 11, 12, 13, 14, 15}) {  // strips, fans, triangles
    Scene s = load_ok(mode_file(i));
    ASSERT_EQ(s.primitives.size(), 1u) << i;
    const Primitive& p = s.primitives[0];
    ASSERT_EQ(p.indices.size(), 6u) << i;
    // Converted strips and fans keep one winding: both triangles face +z, like the square.
    float area = 0.0f;
    for (size_t t = 0; t < 2; ++t) {
      const glm::vec3 a = p.positions[p.indices[3 * t]], b = p.positions[p.indices[3 * t + 1]],
                      c = p.positions[p.indices[3 * t + 2]];
      const glm::vec3 n = glm::cross(b - a, c - a);
      EXPECT_GT(n.z, 0.0f) << "file " << i << " triangle " << t;
      area += 0.5f * glm::length(n);
    }
    EXPECT_NEAR(area, 1.0f, 1e-5f) << i;  // the two triangles tile the unit square
  }
}

TEST(Import, EveryAssimpGltf2FileLoadsOrFailsCleanly) {
  // Hostile and odd inputs (bad types, out-of-range indices, recursion, missing bins, infinities).
  const std::string root = std::string(PM_ASSIMP_MODELS) + "/glTF2";
  ASSERT_TRUE(std::filesystem::exists(root)) << root;
  int files = 0, failures = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(root)) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".gltf" && ext != ".glb") continue;
    ++files;
    Expected<Scene> s = load_scene(entry.path().string());
    if (!s) {
      ++failures;
      EXPECT_NE(s.error().message.find(entry.path().string()), std::string::npos) << s.error().message;
    } else {
      expect_consistent(*s);
    }
  }
  EXPECT_GT(files, 40);
  EXPECT_GT(failures, 5);
}

TEST(Import, HostileAssimpFilesGiveSpecificErrors) {
  auto error_of = [](const std::string& rel) {
    Expected<Scene> s = load_scene(assimp_gltf(rel));
    return s ? std::string("(loaded)") : s.error().message;
  };
  EXPECT_NE(error_of("RecursiveNodes/RecursiveNodes.gltf").find("cycle"), std::string::npos);
  const std::string oob = error_of("IndexOutOfRange/IndexOutOfRange.gltf");
  EXPECT_NE(oob.find("past the vertex count"), std::string::npos) << oob;
  const std::string inf = error_of("BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb");
  EXPECT_NE(inf.find("non-finite"), std::string::npos) << inf;
  EXPECT_NE(inf.find("accessor"), std::string::npos) << inf;
}

TEST(Import, TruncatedGlbFailsWithTheFileName) {
  const std::string bytes = read_bytes(test::test_model("Fox.glb"));
  ASSERT_GT(bytes.size(), 1000u);
  for (size_t keep : {size_t(0), size_t(3), size_t(12), size_t(20), size_t(100), bytes.size() / 2, bytes.size() - 4}) {
    Expected<Scene> s = load_scene_from_memory(bytes.data(), keep, "cut.glb");
    ASSERT_FALSE(s) << keep;
    EXPECT_EQ(s.error().message.rfind("cut.glb: ", 0), 0u) << s.error().message;
  }
  // A glb whose header claims the full length but whose BIN chunk is cut short.
  std::string lying = bytes.substr(0, bytes.size() - 64);
  Expected<Scene> s = load_scene_from_memory(lying.data(), lying.size(), "lying.glb");
  EXPECT_FALSE(s);
}

TEST(Import, MissingFileIsAnError) {
  Expected<Scene> s = load_scene("/nonexistent/model.glb");
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("/nonexistent/model.glb"), std::string::npos);
}

TEST(Import, MemoryBudgetRefusesBeforeAllocating) {
  LoadOptions tight;
  tight.memory_budget = 64 * 1024;
  Expected<Scene> s = load_scene(test::test_model("Fox.glb"), tight);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("memory budget"), std::string::npos) << s.error().message;

  // A tiny document that declares a huge accessor (sparse over a zero base: no bytes behind it).
  GltfText doc;
  const int idx = doc.data(std::vector<uint32_t>{0}, GltfText::kUInt, "SCALAR");
  const int val = doc.floats({1, 2, 3}, "VEC3");
  const int pos = doc.accessor(-1, GltfText::kFloat, 4000000000ull, "VEC3",
                               ",\"sparse\":{\"count\":1,\"indices\":{\"bufferView\":" + std::to_string(idx) +
                                   ",\"componentType\":5125},\"values\":{\"bufferView\":" + std::to_string(val) + "}}");
  Expected<Scene> huge = doc.load("\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(pos) +
                                  "}}]}],\"nodes\":[{\"mesh\":0}]");
  ASSERT_FALSE(huge);
  EXPECT_NE(huge.error().message.find("memory budget"), std::string::npos) << huge.error().message;
}

// ---- Small documents built in the test ----

// A unit quad in z = 0 (4 wedges, 2 triangles), skinned by node 0 to a chain of joints 1 -> 2.
std::string skinned_body(int pos, int idx, const std::string& skin_attributes, const std::string& skin_extra = "",
                         const std::string& primitive_extra = "") {
  std::string prim = "{\"attributes\":{\"POSITION\":" + std::to_string(pos) + skin_attributes + "}";
  if (idx >= 0) prim += ",\"indices\":" + std::to_string(idx);
  prim += primitive_extra + "}";
  return "\"meshes\":[{\"primitives\":[" + prim +
         "]}],\"nodes\":[{\"mesh\":0,\"skin\":0},{\"children\":[2],\"translation\":[0,1,0]},{\"translation\":[1,0,0]}],"
         "\"skins\":[{\"joints\":[1,2]" +
         skin_extra + "}],\"scenes\":[{\"nodes\":[0,1]}],\"scene\":0";
}

const std::vector<float> kQuad = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
const std::vector<uint16_t> kQuadIndices = {0, 1, 2, 0, 2, 3};

std::string attr(const std::string& name, int accessor) { return ",\"" + name + "\":" + std::to_string(accessor); }

TEST(Import, NormalizedByteWeightsAndUShortUvs) {
  GltfText doc;
  const int pos = doc.floats(kQuad, "VEC3");
  const int idx = doc.data(kQuadIndices, GltfText::kUShort, "SCALAR");
  const int joints = doc.data(std::vector<uint8_t>{0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0}, GltfText::kUByte, "VEC4");
  const int weights = doc.data(std::vector<uint8_t>{255, 0, 0, 0, 128, 127, 0, 0, 255, 0, 0, 0, 51, 204, 0, 0},
                               GltfText::kUByte, "VEC4", ",\"normalized\":true");
  const int uvs = doc.data(std::vector<uint16_t>{0, 0, 65535, 0, 65535, 65535, 0, 32768}, GltfText::kUShort, "VEC2",
                           ",\"normalized\":true");
  Expected<Scene> s =
      doc.load(skinned_body(pos, idx, attr("JOINTS_0", joints) + attr("WEIGHTS_0", weights) + attr("TEXCOORD_0", uvs)));
  ASSERT_TRUE(s) << s.error().message;
  const Primitive& p = s->primitives.at(0);
  EXPECT_EQ(p.influence_sets, 1);
  EXPECT_EQ(p.skin, 0);
  EXPECT_EQ(p.node, 0);
  EXPECT_FLOAT_EQ(p.weights[0][0], 1.0f);
  EXPECT_FLOAT_EQ(p.weights[1][0], 128.0f / 255.0f);  // kept as stored, not renormalised
  EXPECT_FLOAT_EQ(p.weights[1][1], 127.0f / 255.0f);
  EXPECT_FLOAT_EQ(p.weights[3][1], 0.8f);
  EXPECT_EQ(p.joints[1][0], 1);
  EXPECT_EQ(p.joints[3][1], 1);
  EXPECT_FLOAT_EQ(p.uvs[2].y, 1.0f);
  EXPECT_NEAR(p.uvs[3].y, 32768.0f / 65535.0f, 1e-7f);
  EXPECT_EQ(p.indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
  // No inverseBindMatrices: identity per joint.
  ASSERT_EQ(s->skins[0].inverse_bind.size(), 2u);
  EXPECT_EQ(s->skins[0].inverse_bind[1], glm::mat4(1.0f));
  EXPECT_EQ(s->nodes[2].parent, 1);
  EXPECT_EQ(s->roots, (std::vector<int>{0, 1}));
}

TEST(Import, TwoInfluenceSetsAndInterleavedStride) {
  GltfText doc;
  // POSITION and NORMAL interleaved in one view of stride 24.
  std::vector<float> interleaved;
  for (int v = 0; v < 4; ++v) interleaved.insert(interleaved.end(), {kQuad[3 * v], kQuad[3 * v + 1], 0, 0, 0, 1});
  const int view = doc.view(interleaved, 24);
  const int pos = doc.accessor(view, GltfText::kFloat, 4, "VEC3");
  const int nrm = doc.accessor(view, GltfText::kFloat, 4, "VEC3", ",\"byteOffset\":12");
  const std::vector<uint16_t> j = {0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0};
  const int j0 = doc.data(j, GltfText::kUShort, "VEC4"), j1 = doc.data(j, GltfText::kUShort, "VEC4");
  const std::vector<float> w = {0.25f, 0.25f, 0, 0, 0.25f, 0.25f, 0, 0, 0.25f, 0.25f, 0, 0, 0.25f, 0.25f, 0, 0};
  const int w0 = doc.floats(w, "VEC4"), w1 = doc.floats(w, "VEC4");
  const int tangent = doc.floats(std::vector<float>(16, 0.5f), "VEC4");
  Expected<Scene> s = doc.load(skinned_body(pos, -1,
                                            attr("NORMAL", nrm) + attr("JOINTS_0", j0) + attr("WEIGHTS_0", w0) +
                                                attr("JOINTS_1", j1) + attr("WEIGHTS_1", w1) + attr("TANGENT", tangent) +
                                                attr("COLOR_0", tangent),
                                            "", ",\"mode\":6,\"targets\":[{\"POSITION\":" + std::to_string(pos) + "}]"));
  ASSERT_TRUE(s) << s.error().message;
  const Primitive& p = s->primitives.at(0);
  EXPECT_EQ(p.influence_sets, 2);
  EXPECT_EQ(p.positions[2], glm::vec3(1, 1, 0));
  EXPECT_EQ(p.normals[2], glm::vec3(0, 0, 1));
  EXPECT_FLOAT_EQ(p.weights[0][4], 0.25f);
  EXPECT_EQ(p.joints[0][5], 1);
  EXPECT_EQ(p.indices, (std::vector<uint32_t>{1, 2, 0, 2, 3, 0}));
  EXPECT_TRUE(p.dropped.empty());
  // Carried: vertex attributes by name, then the morph target's deltas.
  ASSERT_EQ(p.attributes.size(), 3u);
  EXPECT_EQ(p.attributes[0].name, "COLOR_0");
  EXPECT_EQ(p.attributes[0].kind, AttributeKind::kColor);
  EXPECT_EQ(p.attributes[0].components, 4);
  EXPECT_EQ(p.attributes[1].name, "TANGENT");
  EXPECT_EQ(p.attributes[1].kind, AttributeKind::kTangent);
  EXPECT_EQ(p.attributes[1].values, std::vector<float>(16, 0.5f));
  EXPECT_EQ(p.attributes[2].name, "POSITION");
  EXPECT_EQ(p.attributes[2].target, 0);
  EXPECT_EQ(p.attributes[2].kind, AttributeKind::kMorph);
  EXPECT_EQ(p.attributes[2].values[6], 1.0f);  // the quad's own positions as deltas: vertex 2 = (1, 1, 0)
}

TEST(Import, NonIndexedTrianglesAndStrips) {
  GltfText doc;
  // Six wedges: two separate triangles without indices.
  const int tris = doc.floats({0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0, 3, 0, 0, 2, 1, 0}, "VEC3");
  // A strip of 5 vertices zig-zagging along x: 3 triangles, all facing +z.
  const int strip = doc.floats({0, 0, 0, 0, 1, 0, 1, 0, 0, 1, 1, 0, 2, 0, 0}, "VEC3");
  const int fan = doc.floats({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, "VEC3");
  Expected<Scene> s = doc.load("\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(tris) +
                               "}},{\"attributes\":{\"POSITION\":" + std::to_string(strip) +
                               "},\"mode\":5},{\"attributes\":{\"POSITION\":" + std::to_string(fan) +
                               "},\"mode\":6},{\"attributes\":{\"POSITION\":" + std::to_string(fan) +
                               "},\"mode\":1}]}],\"nodes\":[{\"mesh\":0}]");
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_EQ(s->primitives.size(), 3u);
  EXPECT_EQ(s->primitives[0].indices, (std::vector<uint32_t>{0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(s->primitives[0].skin, -1);
  EXPECT_EQ(s->primitives[0].node, 0);
  EXPECT_EQ(s->primitives[0].influence_sets, 0);
  EXPECT_EQ(s->primitives[1].indices, (std::vector<uint32_t>{0, 1, 2, 1, 3, 2, 2, 3, 4}));
  EXPECT_EQ(s->primitives[2].indices, (std::vector<uint32_t>{1, 2, 0, 2, 3, 0}));
  EXPECT_EQ(s->primitives[2].index, 2);
  ASSERT_EQ(s->warnings.size(), 1u);
  EXPECT_NE(s->warnings[0].find("primitive 3"), std::string::npos) << s->warnings[0];
  EXPECT_TRUE(s->roots == std::vector<int>{0});  // no scenes: every parentless node
}

TEST(Import, SparseAccessors) {
  GltfText doc;
  const int base = doc.view(kQuad);
  const int sidx = doc.view(std::vector<uint8_t>{1, 3, 0, 0});
  const int sval = doc.view(std::vector<float>{5, 5, 5, 7, 7, 7});
  const std::string sparse = ",\"sparse\":{\"count\":2,\"indices\":{\"bufferView\":" + std::to_string(sidx) +
                             ",\"componentType\":5121},\"values\":{\"bufferView\":" + std::to_string(sval) + "}}";
  const int over_base = doc.accessor(base, GltfText::kFloat, 4, "VEC3", sparse);
  const int over_zeros = doc.accessor(-1, GltfText::kFloat, 4, "VEC3", sparse);
  const int idx = doc.data(kQuadIndices, GltfText::kUShort, "SCALAR");
  auto prim = [&](int pos) {
    return "{\"attributes\":{\"POSITION\":" + std::to_string(pos) + "},\"indices\":" + std::to_string(idx) + "}";
  };
  Expected<Scene> s = doc.load("\"meshes\":[{\"primitives\":[" + prim(over_base) + "," + prim(over_zeros) +
                               "]}],\"nodes\":[{\"mesh\":0}]");
  ASSERT_TRUE(s) << s.error().message;
  const auto& a = s->primitives.at(0).positions;
  EXPECT_EQ(a, (std::vector<glm::vec3>{{0, 0, 0}, {5, 5, 5}, {1, 1, 0}, {7, 7, 7}}));
  const auto& b = s->primitives.at(1).positions;
  EXPECT_EQ(b, (std::vector<glm::vec3>{{0, 0, 0}, {5, 5, 5}, {0, 0, 0}, {7, 7, 7}}));
}

TEST(Import, MeshInstancedWithAndWithoutSkin) {
  GltfText doc;
  const int pos = doc.floats(kQuad, "VEC3");
  const int joints = doc.data(std::vector<uint8_t>(16, 0), GltfText::kUByte, "VEC4");
  const int weights = doc.floats({1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, "VEC4");
  const std::string mesh = "{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(pos) +
                           attr("JOINTS_0", joints) + attr("WEIGHTS_0", weights) + "},\"mode\":6}]}";
  // Mesh 0: node 0 without skin, node 2 with it. Mesh 1: only without. Mesh 2: not instanced.
  Expected<Scene> s = doc.load("\"meshes\":[" + mesh + "," + mesh + "," + mesh +
                               "],\"nodes\":[{\"mesh\":0},{\"mesh\":1},{\"mesh\":0,\"skin\":0},{}],"
                               "\"skins\":[{\"joints\":[3]}]");
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_EQ(s->primitives.size(), 2u);
  EXPECT_EQ(s->primitives[0].mesh, 0);
  EXPECT_EQ(s->primitives[0].skin, 0);
  EXPECT_EQ(s->primitives[0].node, 2);
  EXPECT_EQ(s->primitives[0].influence_sets, 1);
  EXPECT_EQ(s->primitives[1].mesh, 1);
  EXPECT_EQ(s->primitives[1].skin, -1);
  EXPECT_EQ(s->primitives[1].node, 1);
  EXPECT_TRUE(s->primitives[1].joints.empty());
  EXPECT_NE(std::find(s->primitives[1].dropped.begin(), s->primitives[1].dropped.end(), "JOINTS_0"),
            s->primitives[1].dropped.end());
}

TEST(Import, MaterialOnlyRequiredExtensionsAreAccepted) {
  GltfText doc;
  const int pos = doc.floats(kQuad, "VEC3");
  Expected<Scene> s = doc.load(
      "\"extensionsUsed\":[\"KHR_materials_unlit\",\"KHR_texture_transform\"],"
      "\"extensionsRequired\":[\"KHR_materials_unlit\",\"KHR_texture_transform\"],"
      "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" +
      std::to_string(pos) + "},\"mode\":6}]}],\"nodes\":[{\"mesh\":0}]");
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_EQ(s->primitives.at(0).indices.size(), 6u);
}

TEST(Import, Animations) {
  GltfText doc;
  const int pos = doc.floats(kQuad, "VEC3");
  const int times = doc.floats({0.5f, 1.0f, 2.0f}, "SCALAR");
  const int moves = doc.floats({0, 0, 0, 1, 0, 0, 2, 0, 0}, "VEC3");
  const int turns = doc.data(std::vector<int16_t>{0, 0, 0, 32767, 0, 0, 23170, 23170, 0, 0, 32767, 0}, GltfText::kShort,
                             "VEC4", ",\"normalized\":true");
  const int weights = doc.floats({0, 1, 0.5f}, "SCALAR");
  const int cubic = doc.floats(std::vector<float>(27, 1.0f), "VEC3");
  Expected<Scene> s = doc.load(
      "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(pos) +
      "},\"mode\":6}]}],\"nodes\":[{\"mesh\":0,\"children\":[1]},{\"name\":\"j\"}],"
      "\"animations\":[{\"name\":\"walk\",\"samplers\":["
      "{\"input\":" + std::to_string(times) + ",\"output\":" + std::to_string(moves) + "},"
      "{\"input\":" + std::to_string(times) + ",\"output\":" + std::to_string(turns) + ",\"interpolation\":\"STEP\"},"
      "{\"input\":" + std::to_string(times) + ",\"output\":" + std::to_string(weights) + "},"
      "{\"input\":" + std::to_string(times) + ",\"output\":" + std::to_string(cubic) + ",\"interpolation\":\"CUBICSPLINE\"}],"
      "\"channels\":[{\"sampler\":0,\"target\":{\"node\":1,\"path\":\"translation\"}},"
      "{\"sampler\":1,\"target\":{\"node\":1,\"path\":\"rotation\"}},"
      "{\"sampler\":2,\"target\":{\"node\":0,\"path\":\"weights\"}},"
      "{\"sampler\":3,\"target\":{\"node\":1,\"path\":\"scale\"}}]},"
      "{\"samplers\":[],\"channels\":[]}]");
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_EQ(s->clips.size(), 2u);
  const Clip& c = s->clips[0];
  EXPECT_EQ(c.name, "walk");
  ASSERT_EQ(c.channels.size(), 3u);  // the weights channel (its node's mesh has no targets) is ignored
  EXPECT_FLOAT_EQ(c.start, 0.5f);
  EXPECT_FLOAT_EQ(c.end, 2.0f);
  EXPECT_EQ(c.channels[0].path, AnimPath::kTranslation);
  EXPECT_EQ(c.channels[0].node, 1);
  EXPECT_EQ(c.channels[1].interpolation, Interpolation::kStep);
  ASSERT_EQ(c.channels[1].values.size(), 12u);
  EXPECT_FLOAT_EQ(c.channels[1].values[3], 1.0f);  // normalized SHORT 32767 -> 1
  EXPECT_NEAR(c.channels[1].values[6], std::sqrt(0.5f), 1e-4f);
  EXPECT_EQ(c.channels[2].interpolation, Interpolation::kCubicSpline);
  EXPECT_EQ(c.channels[2].values.size(), 27u);
  EXPECT_TRUE(s->clips[1].channels.empty());
  EXPECT_FALSE(s->warnings.empty());  // mentions the dropped morph channel
}

// ---- Malformed documents: each must give an error that names the problem ----

std::string error_of(const GltfText& doc, const std::string& body) {
  Expected<Scene> s = doc.load(body);
  return s ? std::string("(loaded)") : s.error().message;
}

// Compression and quantisation extensions are decoded (compressed_input_test.cpp); declared but
// unused, they change nothing.
TEST(ImportErrors, CompressionExtensionsDeclaredButUnusedLoad) {
  GltfText doc;
  const int pos = doc.floats(kQuad, "VEC3");
  const int idx = doc.data(kQuadIndices, GltfText::kUShort, "SCALAR");
  const std::string mesh = ",\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(pos) +
                           "},\"indices\":" + std::to_string(idx) + "}]}],\"nodes\":[{\"mesh\":0}]";
  for (const char* ext : {"KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_mesh_quantization"}) {
    const std::string e = error_of(doc, std::string("\"extensionsUsed\":[\"") + ext + "\"],\"extensionsRequired\":[\"" +
                                            ext + "\"]" + mesh);
    EXPECT_EQ(e, "(loaded)") << ext;
  }
}

// The Draco-compressed engine of Debian's assimp-testmodels (static, 29 meshes) decodes.
TEST(Import, DracoCompressedAssimpModelDecodes) {
  Expected<Scene> s = load_scene(assimp_gltf("draco/2CylinderEngine.gltf"));
  ASSERT_TRUE(s) << s.error().message;
  std::size_t triangles = 0;
  for (const Primitive& p : s->primitives) triangles += p.indices.size() / 3;
  EXPECT_EQ(triangles, 65311u);  // the indices accessors' counts / 3
  EXPECT_EQ(std::count(s->source->model.extensionsRequired.begin(), s->source->model.extensionsRequired.end(),
                       "KHR_draco_mesh_compression"),
            0);
  // The decoded positions fill the box the exporter declared: inside it, within 1% of its size.
  for (const Primitive& p : s->primitives) {
    const tinygltf::Accessor& a =
        s->source->model.accessors[s->source->model.meshes[p.mesh].primitives[p.index].attributes.at("POSITION")];
    ASSERT_EQ(a.minValues.size(), 3u);
    glm::vec3 lo(1e30f), hi(-1e30f);
    for (const glm::vec3& v : p.positions) {
      lo = glm::min(lo, v);
      hi = glm::max(hi, v);
    }
    for (int c = 0; c < 3; ++c) {
      const double tol = 1e-2 * (a.maxValues[c] - a.minValues[c]) + 1e-6;
      EXPECT_GE(lo[c], a.minValues[c] - 1e-6) << "mesh " << p.mesh;
      EXPECT_LE(hi[c], a.maxValues[c] + 1e-6) << "mesh " << p.mesh;
      EXPECT_NEAR(lo[c], a.minValues[c], tol) << "mesh " << p.mesh;
      EXPECT_NEAR(hi[c], a.maxValues[c], tol) << "mesh " << p.mesh;
    }
  }
}

TEST(ImportErrors, SkinDataThatDoesNotFitItsSkin) {
  GltfText doc;
  const int pos = doc.floats(kQuad, "VEC3");
  const int idx = doc.data(kQuadIndices, GltfText::kUShort, "SCALAR");
  const int bad_joints = doc.data(std::vector<uint8_t>{0, 0, 0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0}, GltfText::kUByte, "VEC4");
  const int joints = doc.data(std::vector<uint8_t>(16, 0), GltfText::kUByte, "VEC4");
  const int weights = doc.floats({1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, "VEC4");
  const int negative = doc.floats({1, 0, 0, 0, 1, 0, 0, 0, 1.5f, -0.5f, 0, 0, 1, 0, 0, 0}, "VEC4");
  const int zero = doc.floats({1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 0}, "VEC4");
  const int ibm3 = doc.floats(std::vector<float>(48, 0.0f), "MAT4");
  const int three = doc.floats({0, 0, 0, 1, 0, 0, 1, 1, 0}, "VEC4");  // 9 floats: 2 VEC4s + junk

  std::string e = error_of(doc, skinned_body(pos, idx, attr("JOINTS_0", bad_joints) + attr("WEIGHTS_0", weights)));
  EXPECT_NE(e.find("joint 2 is past"), std::string::npos) << e;
  EXPECT_NE(e.find("vertex 1"), std::string::npos) << e;

  e = error_of(doc, skinned_body(pos, idx, attr("JOINTS_0", joints) + attr("WEIGHTS_0", negative)));
  EXPECT_NE(e.find("mesh 0 primitive 0 vertex 2: negative weight"), std::string::npos) << e;

  // Weights summing to 0 (written by exporters) take the nearest weighted vertex's; only a mesh
  // with no weighted vertex at all is refused.
  {
    Expected<Scene> s = doc.load(skinned_body(pos, idx, attr("JOINTS_0", joints) + attr("WEIGHTS_0", zero)));
    ASSERT_TRUE(s) << s.error().message;
    EXPECT_EQ(s->primitives[0].weights[3], s->primitives[0].weights[0]);  // vertex 0 (0,0,0) is nearest to 3 (0,1,0) of the
    const std::string note =                                              // two at distance 1: the lower index wins
        "mesh 0: 1 vertices with weights summing to 0 took the weights of their nearest weighted vertex";
    EXPECT_EQ(std::count(s->warnings.begin(), s->warnings.end(), note), 1);
  }
  const int all_zero = doc.floats(std::vector<float>(16, 0.0f), "VEC4");
  e = error_of(doc, skinned_body(pos, idx, attr("JOINTS_0", joints) + attr("WEIGHTS_0", all_zero)));
  EXPECT_NE(e.find("mesh 0: the weights of every vertex sum to 0"), std::string::npos) << e;

  e = error_of(doc, skinned_body(pos, idx, attr("JOINTS_0", joints) + attr("WEIGHTS_0", weights),
                                 ",\"inverseBindMatrices\":" + std::to_string(ibm3)));
  EXPECT_NE(e.find("inverseBindMatrices has 3 matrices for 2 joints"), std::string::npos) << e;

  e = error_of(doc, skinned_body(pos, idx, attr("JOINTS_0", joints) + attr("WEIGHTS_0", three)));
  EXPECT_NE(e.find("differs from POSITION count"), std::string::npos) << e;

  e = error_of(doc, skinned_body(pos, idx, ""));
  EXPECT_NE(e.find("no JOINTS_0/WEIGHTS_0"), std::string::npos) << e;

  e = error_of(doc, skinned_body(pos, idx, attr("JOINTS_0", joints) + attr("WEIGHTS_0", weights) + attr("JOINTS_1", joints)));
  EXPECT_NE(e.find("JOINTS_1 and WEIGHTS_1"), std::string::npos) << e;

  // Unnormalized integer weights are not weights.
  const int raw = doc.data(std::vector<uint8_t>(16, 1), GltfText::kUByte, "VEC4");
  e = error_of(doc, skinned_body(pos, idx, attr("JOINTS_0", joints) + attr("WEIGHTS_0", raw)));
  EXPECT_NE(e.find("stored as UNSIGNED_BYTE, expected FLOAT or normalized UNSIGNED_BYTE"), std::string::npos) << e;

  const std::string body = skinned_body(pos, idx, attr("JOINTS_0", joints) + attr("WEIGHTS_0", weights));
  std::string bad_joint_node = body;
  bad_joint_node.replace(bad_joint_node.find("\"joints\":[1,2]"), 14, "\"joints\":[1,9]");
  e = error_of(doc, bad_joint_node);
  EXPECT_NE(e.find("skin 0: joint node 9 does not exist"), std::string::npos) << e;
  EXPECT_EQ(error_of(doc, body), "(loaded)");
}

TEST(ImportErrors, AccessorsOutsideTheirBuffers) {
  GltfText doc;
  const int view = doc.view(kQuad);  // 48 bytes
  const int idx = doc.data(kQuadIndices, GltfText::kUShort, "SCALAR");
  const int nan = doc.floats({0, 0, 0, 1, 0, 0, 1, std::numeric_limits<float>::quiet_NaN(), 0, 0, 1, 0}, "VEC3");
  auto body = [&](int pos) {
    return "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(pos) +
           "},\"indices\":" + std::to_string(idx) + "}]}],\"nodes\":[{\"mesh\":0}]";
  };
  const int too_many = doc.accessor(view, GltfText::kFloat, 5, "VEC3");
  const int offset = doc.accessor(view, GltfText::kFloat, 4, "VEC3", ",\"byteOffset\":4");
  const int no_view = doc.accessor(7, GltfText::kFloat, 4, "VEC3");
  const int wrong_type = doc.accessor(view, GltfText::kFloat, 6, "VEC2");
  const int ints = doc.accessor(view, GltfText::kUInt, 4, "VEC3");  // not even KHR_mesh_quantization allows it
  const int few = doc.accessor(view, GltfText::kFloat, 2, "VEC3");
  std::string e = error_of(doc, body(too_many));
  EXPECT_NE(e.find("accessor " + std::to_string(too_many)), std::string::npos) << e;
  EXPECT_NE(e.find("run past bufferView"), std::string::npos) << e;
  EXPECT_NE(error_of(doc, body(offset)).find("run past bufferView"), std::string::npos);
  EXPECT_NE(error_of(doc, body(no_view)).find("bufferView 7 does not exist"), std::string::npos);
  EXPECT_NE(error_of(doc, body(wrong_type)).find("type is VEC2, expected VEC3"), std::string::npos);
  EXPECT_NE(error_of(doc, body(ints)).find("stored as UNSIGNED_INT, expected FLOAT or BYTE"), std::string::npos);
  e = error_of(doc, body(few));
  EXPECT_NE(e.find("index 2 at 2 is past the vertex count 2"), std::string::npos) << e;
  e = error_of(doc, body(nan));
  EXPECT_NE(e.find("accessor " + std::to_string(nan) + " (mesh 0 primitive 0 POSITION): non-finite value at element 2"),
            std::string::npos)
      << e;
  EXPECT_NE(error_of(doc, body(99)).find("accessor 99 does not exist"), std::string::npos);

  // A byteStride smaller than the element.
  GltfText strided;
  const int v = strided.view(kQuad, 8);
  const int pos = strided.accessor(v, GltfText::kFloat, 4, "VEC3");
  EXPECT_NE(error_of(strided, "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(pos) +
                                  "}}]}],\"nodes\":[{\"mesh\":0}]")
                .find("smaller than an element"),
            std::string::npos);
}

TEST(ImportErrors, BadSparseAccessors) {
  GltfText doc;
  const int base = doc.view(kQuad);
  const int sidx = doc.view(std::vector<uint8_t>{1, 9, 0, 0});
  const int sval = doc.view(std::vector<float>{5, 5, 5, 7, 7, 7});
  auto sparse = [&](int count, int offset) {
    return ",\"sparse\":{\"count\":" + std::to_string(count) + ",\"indices\":{\"bufferView\":" + std::to_string(sidx) +
           ",\"componentType\":5121},\"values\":{\"bufferView\":" + std::to_string(sval) +
           ",\"byteOffset\":" + std::to_string(offset) + "}}";
  };
  auto body = [&](int pos) {
    return "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(pos) +
           "},\"mode\":6}]}],\"nodes\":[{\"mesh\":0}]";
  };
  const int index_past = doc.accessor(base, GltfText::kFloat, 4, "VEC3", sparse(2, 0));
  const int values_past = doc.accessor(base, GltfText::kFloat, 4, "VEC3", sparse(1, 16));
  const int too_many = doc.accessor(base, GltfText::kFloat, 4, "VEC3", sparse(5, 0));
  EXPECT_NE(error_of(doc, body(index_past)).find("sparse index 9 is past"), std::string::npos);
  EXPECT_NE(error_of(doc, body(values_past)).find("sparse values"), std::string::npos);
  EXPECT_NE(error_of(doc, body(too_many)).find("sparse count 5"), std::string::npos);
}

TEST(ImportErrors, NodeGraphs) {
  GltfText doc;
  EXPECT_NE(error_of(doc, "\"nodes\":[{\"children\":[1]},{\"children\":[2]},{\"children\":[1]}]").find("two parents"),
            std::string::npos);
  EXPECT_NE(error_of(doc, "\"nodes\":[{},{\"children\":[2]},{\"children\":[1]}]").find("cycle"), std::string::npos);
  EXPECT_NE(error_of(doc, "\"nodes\":[{\"children\":[0]}]").find("own child"), std::string::npos);
  EXPECT_NE(error_of(doc, "\"nodes\":[{\"children\":[5]}]").find("child 5 does not exist"), std::string::npos);
  EXPECT_NE(error_of(doc, "\"nodes\":[{\"mesh\":3}]").find("mesh 3 does not exist"), std::string::npos);
  EXPECT_NE(error_of(doc, "\"nodes\":[{\"children\":[1]},{}],\"scenes\":[{\"nodes\":[1]}]").find("not a root"),
            std::string::npos);
  EXPECT_NE(error_of(doc, "\"nodes\":[{\"rotation\":[0,0,0,0]}]").find("unit quaternion"), std::string::npos);
  EXPECT_NE(error_of(doc, "\"nodes\":[{\"translation\":[0,1]}]").find("translation"), std::string::npos);
  EXPECT_EQ(error_of(doc, "\"nodes\":[{\"children\":[1]},{}],\"scenes\":[{\"nodes\":[0]}]"), "(loaded)");
}

TEST(ImportErrors, BadAnimations) {
  GltfText doc;
  const int times = doc.floats({0, 1, 0.5f}, "SCALAR");
  const int sorted = doc.floats({0, 1, 1, 2}, "SCALAR");  // repeated key times are allowed
  const int moves = doc.floats(std::vector<float>(12, 0.0f), "VEC3");
  auto body = [&](int input, int output, const std::string& interpolation, const std::string& path = "translation") {
    return "\"nodes\":[{}],\"animations\":[{\"samplers\":[{\"input\":" + std::to_string(input) +
           ",\"output\":" + std::to_string(output) + ",\"interpolation\":\"" + interpolation +
           "\"}],\"channels\":[{\"sampler\":0,\"target\":{\"node\":0,\"path\":\"" + path + "\"}}]}]";
  };
  EXPECT_NE(error_of(doc, body(times, moves, "LINEAR")).find("key times decrease at key 2"), std::string::npos);
  EXPECT_NE(error_of(doc, body(sorted, moves, "CUBICSPLINE")).find("output has 4 values for 4 keys"), std::string::npos);
  EXPECT_NE(error_of(doc, body(sorted, moves, "SMOOTH")).find("unknown interpolation"), std::string::npos);
  EXPECT_NE(error_of(doc, body(sorted, moves, "LINEAR", "rotation")).find("type is VEC3, expected VEC4"),
            std::string::npos);
  EXPECT_EQ(error_of(doc, body(sorted, moves, "LINEAR")), "(loaded)");
  EXPECT_EQ(error_of(doc, body(sorted, moves, "STEP")), "(loaded)");
}

// Random edits to numbers in a valid document: every result is a scene or an error, never a crash.
TEST(ImportErrors, MutatedDocumentsNeverCrash) {
  GltfText doc;
  const int pos = doc.floats(kQuad, "VEC3");
  const int idx = doc.data(kQuadIndices, GltfText::kUShort, "SCALAR");
  const int joints = doc.data(std::vector<uint8_t>{0, 1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0}, GltfText::kUByte, "VEC4");
  const int weights = doc.floats({1, 0, 0, 0, 0.5f, 0.5f, 0, 0, 1, 0, 0, 0, 0.5f, 0.5f, 0, 0}, "VEC4");
  const int times = doc.floats({0, 1}, "SCALAR");
  const int turns = doc.floats({0, 0, 0, 1, 0, 0, 1, 0}, "VEC4");
  const std::string body =
      skinned_body(pos, idx, attr("JOINTS_0", joints) + attr("WEIGHTS_0", weights)) +
      ",\"animations\":[{\"samplers\":[{\"input\":" + std::to_string(times) + ",\"output\":" + std::to_string(turns) +
      "}],\"channels\":[{\"sampler\":0,\"target\":{\"node\":2,\"path\":\"rotation\"}}]}]";
  const std::string original = doc.json(body);
  ASSERT_TRUE(load_scene_from_memory(original.data(), original.size(), "m.gltf"));
  const size_t json_end = original.find("\"bufferViews\"");  // mutate structure, not the base64 payload
  std::mt19937 rng(7);
  int loaded = 0, failed = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::string text = original;
    for (int edits = 0; edits < 3; ++edits) {
      size_t at = json_end + rng() % (text.size() - json_end);
      while (at < text.size() && !std::isdigit(uint8_t(text[at]))) ++at;
      if (at >= text.size()) continue;
      static const char* replacements[] = {"0", "1", "9", "65535", "-1", "4294967295", "1e9", "3"};
      text.replace(at, 1, replacements[rng() % 8]);
    }
    Expected<Scene> s = load_scene_from_memory(text.data(), text.size(), "m.gltf");
    if (s) {
      ++loaded;
      expect_consistent(*s);
    } else {
      ++failed;
      EXPECT_FALSE(s.error().message.empty());
    }
  }
  EXPECT_GT(failed, 50);
  // 9 load since issue 20: 4294967295 (and digits spliced into longer integers) in an index is
  // refused at full width now, where tinygltf read it as -1 (an accessor without data) before.
  EXPECT_GT(loaded, 5);
}

TEST(ImportErrors, MemoryInputDoesNotReadExternalFiles) {
  const std::string text =
      "{\"asset\":{\"version\":\"2.0\"},\"buffers\":[{\"byteLength\":4,\"uri\":\"/etc/hostname\"}]}";
  Expected<Scene> s = load_scene_from_memory(text.data(), text.size(), "ext.gltf");
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().message.rfind("ext.gltf: ", 0), 0u) << s.error().message;
}

}  // namespace
}  // namespace pm
