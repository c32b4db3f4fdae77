// Compressed and quantised inputs: Draco (glTF-Transform), meshopt and KHR_mesh_quantization
// (gltfpack) versions of a real model, made at test time, build to a PM whose finest level is the
// uncompressed model within the quantisation step; every quantised accessor form reads correctly.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "gltf_text.h"
#include "pm/container.h"
#include "pm/skeleton.h"
#include "test_data.h"

namespace fs = std::filesystem;

namespace pm {
namespace {

using test::GltfText;

// World positions (bind pose, skinned where skinned) of every wedge the primitives' triangles use.
std::vector<glm::vec3> bind_pose_points(const Scene& scene) {
  const auto globals = global_transforms(scene, rest_pose(scene));
  std::vector<glm::vec3> out;
  for (const Primitive& p : scene.primitives) {
    std::vector<char> used(p.positions.size(), 0);
    for (uint32_t i : p.indices) used[i] = 1;
    const auto joints = p.skin >= 0 ? joint_matrices(scene, p.skin, globals) : std::vector<glm::mat4>{};
    for (std::size_t v = 0; v < p.positions.size(); ++v) {
      if (!used[v]) continue;
      out.push_back(p.skin >= 0 ? skin_point(joints, p.joints[v], p.weights[v], 4 * p.influence_sets, p.positions[v])
                                : glm::vec3(globals[std::size_t(p.node)] * glm::vec4(p.positions[v], 1.0f)));
    }
  }
  return out;
}

// Largest distance from a point of `a` to its nearest point of `b`.
float one_sided_hausdorff(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b) {
  float worst = 0.0f;
  for (const glm::vec3& p : a) {
    float best = std::numeric_limits<float>::max();
    for (const glm::vec3& q : b) best = std::min(best, glm::dot(p - q, p - q));
    worst = std::max(worst, best);
  }
  return std::sqrt(worst);
}

std::size_t triangles(const Scene& scene) {
  std::size_t n = 0;
  for (const Primitive& p : scene.primitives) n += p.indices.size() / 3;
  return n;
}

nlohmann::json glb_json(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  uint32_t length = 0;
  std::memcpy(&length, bytes.data() + 12, 4);
  return nlohmann::json::parse(bytes.begin() + 20, bytes.begin() + 20 + length);
}

bool lists(const nlohmann::json& doc, const char* list, const std::string& name) {
  if (!doc.contains(list)) return false;
  for (const auto& e : doc[list])
    if (e == name) return true;
  return false;
}

struct Variant {
  std::string name;      // file stem
  std::string command;   // makes it: {in} and {out} are substituted
  std::string extension; // the extension the variant must declare
  int position_bits;     // quantisation of positions
};

std::string make_variant(const Variant& v, const std::string& in) {
  const std::string out = test::temp_path(v.name + ".glb");
  std::string cmd = v.command;
  cmd.replace(cmd.find("{in}"), 4, "'" + in + "'");
  cmd.replace(cmd.find("{out}"), 5, "'" + out + "'");
  std::string log;
  if (test::run_command(cmd, &log) != 0 || !fs::exists(out)) {
    ADD_FAILURE() << "making " << v.name << " failed (scripts/setup.sh installs gltfpack and glTF-Transform): "
                  << cmd << "\n" << log;
    throw std::runtime_error("cannot make " + v.name);
  }
  return out;
}

const std::string kGltfTransform = "'" PM_SOURCE_DIR "/.tools/gltf-transform/node_modules/.bin/gltf-transform'";

TEST(CompressedInput, DracoMeshoptAndQuantisedFoxBuildToTheUncompressedModel) {
  const std::string original = test::test_model("Fox.glb");
  auto reference = load_scene(original);
  ASSERT_TRUE(reference) << reference.error().message;
  const std::vector<glm::vec3> ref_points = bind_pose_points(*reference);
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(std::numeric_limits<float>::lowest());
  for (const glm::vec3& p : ref_points) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  const float extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});

  const std::vector<Variant> variants = {
      {"fox_draco", kGltfTransform + " draco {in} {out} --quantize-position 14", "KHR_draco_mesh_compression", 14},
      {"fox_draco_edgebreaker", kGltfTransform + " draco {in} {out} --method edgebreaker --quantize-position 12",
       "KHR_draco_mesh_compression", 12},
      {"fox_meshopt", "gltfpack -i {in} -o {out} -cc", "EXT_meshopt_compression", 14},
      {"fox_meshopt_fallback", "gltfpack -i {in} -o {out} -cf", "EXT_meshopt_compression", 14},
      {"fox_quantised", "gltfpack -i {in} -o {out} -vp 12 -vn 12", "KHR_mesh_quantization", 12},
      {"fox_quantised_normalised", "gltfpack -i {in} -o {out} -vpn -vp 16 -vt 16", "KHR_mesh_quantization", 16},
  };
  for (const Variant& v : variants) {
    SCOPED_TRACE(v.name);
    const std::string in = make_variant(v, original);
    ASSERT_TRUE(lists(glb_json(in), "extensionsUsed", v.extension)) << in << " does not use " << v.extension;
    const std::string out = test::temp_path(v.name + ".pm.glb");
    std::string log;
    ASSERT_EQ(test::run_command(std::string("'") + PM_PMBUILD + "' -q -i '" + in + "' -o '" + out + "'", &log), 0)
        << log;
    EXPECT_EQ(test::run_command("'" PM_SOURCE_DIR "/scripts/validate_gltf.sh' '" + out + "'", &log), 0) << log;
    const nlohmann::json doc = glb_json(out);
    for (const char* ext : {"KHR_draco_mesh_compression", "EXT_meshopt_compression", "KHR_mesh_quantization"}) {
      EXPECT_FALSE(lists(doc, "extensionsUsed", ext)) << out << " still lists " << ext;
      EXPECT_FALSE(lists(doc, "extensionsRequired", ext)) << out << " still requires " << ext;
    }
    auto container = load_container(out);
    ASSERT_TRUE(container) << container.error().message;
    EXPECT_EQ(triangles(container->scene), triangles(*reference));
    const std::vector<glm::vec3> points = bind_pose_points(container->scene);
    // A coordinate is off by at most half a step; a point by sqrt(3)/2 of one.
    const float step = extent / float((1 << v.position_bits) - 1);
    EXPECT_LE(one_sided_hausdorff(points, ref_points), step) << "step " << step;
    EXPECT_LE(one_sided_hausdorff(ref_points, points), step) << "step " << step;
  }
}

// One triangle stored in every form KHR_mesh_quantization allows, read back as the same floats.
TEST(CompressedInput, EveryQuantisedFormReadsAsItsValue) {
  struct Form {
    int component;
    bool normalized;
    double scale;  // stored integer -> value
  };
  const std::vector<Form> position_forms = {
      {GltfText::kByte, false, 1.0},           {GltfText::kByte, true, 1.0 / 127},
      {GltfText::kUByte, false, 1.0},          {GltfText::kUByte, true, 1.0 / 255},
      {GltfText::kShort, false, 1.0},          {GltfText::kShort, true, 1.0 / 32767},
      {GltfText::kUShort, false, 1.0},         {GltfText::kUShort, true, 1.0 / 65535},
  };
  const std::vector<int> stored = {0, 0, 0, 100, 0, 0, 0, 100, 0};  // fits every component type
  for (const Form& f : position_forms) {
    SCOPED_TRACE(std::to_string(f.component) + (f.normalized ? " normalized" : ""));
    GltfText doc;
    std::string bytes;
    for (int s : stored) {
      if (f.component == GltfText::kByte || f.component == GltfText::kUByte) {
        bytes.push_back(char(s));
      } else {
        const uint16_t v = uint16_t(s);
        bytes.append(reinterpret_cast<const char*>(&v), 2);
      }
    }
    while (bytes.size() % 4) bytes.push_back('\0');
    const int view = doc.view(std::vector<char>(bytes.begin(), bytes.end()));
    const std::string norm = f.normalized ? ",\"normalized\":true" : "";
    const int pos = doc.accessor(view, f.component, 3, "VEC3", norm + ",\"min\":[0,0,0],\"max\":[1,1,0]");
    // UVs as normalized signed shorts (a KHR_mesh_quantization form).
    const int uv = doc.data(std::vector<int16_t>{0, 0, 32767, 0, 0, 32767}, GltfText::kShort, "VEC2",
                            ",\"normalized\":true");
    auto scene = doc.load("\"extensionsUsed\":[\"KHR_mesh_quantization\"],\"extensionsRequired\":[\"KHR_mesh_quantization\"],"
                          "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(pos) +
                          ",\"TEXCOORD_0\":" + std::to_string(uv) + "}}]}],\"nodes\":[{\"mesh\":0}]");
    ASSERT_TRUE(scene) << scene.error().message;
    ASSERT_EQ(scene->primitives.size(), 1u);
    const Primitive& p = scene->primitives[0];
    ASSERT_EQ(p.positions.size(), 3u);
    for (int v = 0; v < 3; ++v)
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(p.positions[v][c], stored[3 * v + c] * f.scale, 1e-6);
    EXPECT_NEAR(p.uvs[1].x, 1.0f, 1e-6);
    EXPECT_NEAR(p.uvs[2].y, 1.0f, 1e-6);
  }
  // A normalized-short NORMAL and a normalized-byte one.
  for (int component : {GltfText::kByte, GltfText::kShort}) {
    GltfText doc;
    const int pos = doc.floats({0, 0, 0, 1, 0, 0, 0, 1, 0}, "VEC3");
    int nrm;
    if (component == GltfText::kByte)  // rows padded to 4 bytes, as vertex attributes must be
      nrm = doc.accessor(doc.view(std::vector<int8_t>{0, 0, 127, 0, 0, 0, 127, 0, 0, 0, 127, 0}, 4), component, 3,
                         "VEC3", ",\"normalized\":true");
    else
      nrm = doc.data(std::vector<int16_t>{0, 0, 32767, 0, 0, 32767, 0, 0, 32767}, component, "VEC3",
                     ",\"normalized\":true");
    auto scene = doc.load("\"extensionsUsed\":[\"KHR_mesh_quantization\"],\"extensionsRequired\":[\"KHR_mesh_quantization\"],"
                          "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(pos) +
                          ",\"NORMAL\":" + std::to_string(nrm) + "}}]}],\"nodes\":[{\"mesh\":0}]");
    ASSERT_TRUE(scene) << scene.error().message;
    EXPECT_NEAR(scene->primitives[0].normals[0].z, 1.0f, 1e-6);
  }
}

}  // namespace
}  // namespace pm
