// Scenes as they come, made from the Fox by editing its JSON: several skins in one file, one skin
// shared by several meshes, one mesh instanced by several nodes (skinned and static), a skinned
// mesh whose node has a transform (ignored by glTF, warned), a mesh without area next to one with,
// vertices whose weights sum to 0. Each builds, validator-clean, and reads back.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "pm/container.h"
#include "test_data.h"

using json = nlohmann::json;

namespace pm {
namespace {

struct Glb {
  json doc;
  std::string bin;
};

Glb read_glb(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  uint32_t json_length = 0, bin_length = 0;
  std::memcpy(&json_length, bytes.data() + 12, 4);
  const std::size_t bin_at = 20 + ((json_length + 3) & ~3u);
  std::memcpy(&bin_length, bytes.data() + bin_at, 4);
  return {json::parse(bytes.substr(20, json_length)), bytes.substr(bin_at + 8, bin_length)};
}

std::string write_glb(const Glb& g, const std::string& name) {
  std::string text = g.doc.dump();
  while (text.size() % 4) text += ' ';
  std::string bin = g.bin;
  while (bin.size() % 4) bin += '\0';
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const std::string path = test::temp_path(name);
  std::ofstream(path, std::ios::binary) << "glTF" << u32(2) << u32(uint32_t(28 + text.size() + bin.size()))
                                        << u32(uint32_t(text.size())) << "JSON" << text << u32(uint32_t(bin.size()))
                                        << "BIN" << '\0' << bin;
  return path;
}

struct Built {
  int status;
  std::string log;
  json report;
};

Built pmbuild(const std::string& in, const std::string& out, const std::string& args = "") {
  Built b;
  const std::string report = out + ".json";
  b.status = test::run_command(std::string("'") + PM_PMBUILD + "' -i '" + in + "' -o '" + out + "' --report '" +
                                   report + "'" + args,
                               &b.log);
  if (b.status == 0) {
    std::ifstream f(report);
    b.report = json::parse(f);
  }
  return b;
}

void expect_clean(const std::string& path) {
  std::string log;
  EXPECT_EQ(test::run_command("'" PM_SOURCE_DIR "/scripts/validate_gltf.sh' '" + path + "'", &log), 0) << log;
}

bool has_warning(const Built& b, const std::string& text) {
  for (const auto& w : b.report["warnings"])
    if (w.get<std::string>().find(text) != std::string::npos) return b.log.find(text) != std::string::npos;
  return false;
}

// Builds `in` to a container and a --ratio 0.25 glTF; both validator-clean, the container reads back.
Built build_both(const std::string& in, std::size_t domains) {
  const std::string out = in + ".pm.glb", low = in + ".r25.glb";
  Built b = pmbuild(in, out);
  EXPECT_EQ(b.status, 0) << b.log;
  expect_clean(out);
  auto c = load_container(out);
  EXPECT_TRUE(c) << c.error().message;
  if (c) {
    EXPECT_EQ(c->domains.size(), domains);
  }
  const Built r = pmbuild(in, low, " --ratio 0.25");
  EXPECT_EQ(r.status, 0) << r.log;
  expect_clean(low);
  return b;
}

Glb fox() { return read_glb(test::test_model("Fox.glb")); }

int fox_mesh_node(const json& doc) {
  for (std::size_t n = 0; n < doc["nodes"].size(); ++n)
    if (doc["nodes"][n].contains("mesh")) return int(n);
  return -1;
}

void add_root(json& doc, const json& node) {
  doc["nodes"].push_back(node);
  doc["scenes"][doc.value("scene", 0)]["nodes"].push_back(doc["nodes"].size() - 1);
}

TEST(Scenes, TwoSkinsInOneFile) {
  Glb g = fox();
  g.doc["skins"].push_back(g.doc["skins"][0]);  // the same joints, a skin of its own
  g.doc["meshes"].push_back(g.doc["meshes"][0]);
  add_root(g.doc, {{"mesh", 1}, {"skin", 1}});
  const Built b = build_both(write_glb(g, "two_skins.glb"), 2);
  EXPECT_EQ(b.report["domains"].size(), 2u);
}

TEST(Scenes, OneSkinSharedByTwoMeshes) {
  Glb g = fox();
  g.doc["meshes"].push_back(g.doc["meshes"][0]);
  add_root(g.doc, {{"mesh", 1}, {"skin", 0}});
  const Built b = build_both(write_glb(g, "shared_skin.glb"), 1);
  ASSERT_EQ(b.report["domains"].size(), 1u);
  EXPECT_EQ(b.report["domains"][0]["triangles_finest"], 2 * 576);
}

TEST(Scenes, OneSkinnedMeshInstancedByTwoNodes) {
  Glb g = fox();
  add_root(g.doc, {{"mesh", 0}, {"skin", 0}});
  const Built b = build_both(write_glb(g, "instanced_skinned.glb"), 1);
  EXPECT_EQ(b.report["domains"][0]["triangles_finest"], 576);
}

TEST(Scenes, SkinnedMeshNodeWithATransformIsWarned) {
  Glb g = fox();
  const int node = fox_mesh_node(g.doc);
  g.doc["nodes"][node]["translation"] = {1.0, 2.0, 3.0};
  const Built b = build_both(write_glb(g, "skinned_node_moved.glb"), 1);
  EXPECT_TRUE(has_warning(b, "node " + std::to_string(node) + " skins mesh 0 and has a transform of its own")) << b.log;
}

// A static mesh (the Fox's geometry without its skin) drawn by three nodes, next to the skinned Fox.
TEST(Scenes, StaticMeshInstancedByThreeNodes) {
  Glb g = fox();
  json mesh = g.doc["meshes"][0];
  for (auto& p : mesh["primitives"]) {
    p["attributes"].erase("JOINTS_0");
    p["attributes"].erase("WEIGHTS_0");
  }
  g.doc["meshes"].push_back(mesh);
  for (double x : {100.0, 200.0, 300.0}) add_root(g.doc, {{"mesh", 1}, {"translation", {x, 0.0, 0.0}}});
  const Built b = build_both(write_glb(g, "instanced_static.glb"), 2);
  EXPECT_EQ(b.report["domains"].size(), 2u);
}

// A mesh whose every triangle lies on a line passes through unchanged; the Fox is built.
TEST(Scenes, MeshWithoutAreaPassesThrough) {
  Glb g = fox();
  const std::size_t at = (g.bin.size() + 3) & ~std::size_t(3);
  g.bin.resize(at, '\0');
  const float line[] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0};
  g.bin.append(reinterpret_cast<const char*>(line), sizeof line);
  const uint16_t idx[] = {0, 1, 2, 1, 2, 3};
  g.bin.append(reinterpret_cast<const char*>(idx), sizeof idx);
  g.doc["buffers"][0]["byteLength"] = g.bin.size();
  const int views = int(g.doc["bufferViews"].size()), accessors = int(g.doc["accessors"].size());
  g.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at}, {"byteLength", sizeof line}});
  g.doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", at + sizeof line}, {"byteLength", sizeof idx}});
  g.doc["accessors"].push_back({{"bufferView", views}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"},
                                {"min", {0, 0, 0}}, {"max", {3, 0, 0}}});
  g.doc["accessors"].push_back({{"bufferView", views + 1}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}});
  g.doc["meshes"].push_back({{"primitives", {{{"attributes", {{"POSITION", accessors}}}, {"indices", accessors + 1}}}}});
  add_root(g.doc, {{"mesh", 1}});
  const std::string in = write_glb(g, "flat_mesh.glb");
  const Built b = build_both(in, 1);
  EXPECT_TRUE(has_warning(b, "mesh 1: no triangle has area, passed through unsimplified")) << b.log;
  // Unchanged: the same accessors, the same six indices.
  const Glb out = read_glb(in + ".pm.glb");
  EXPECT_EQ(out.doc["meshes"][1]["primitives"][0]["attributes"], g.doc["meshes"][1]["primitives"][0]["attributes"]);
  EXPECT_EQ(out.doc["meshes"][1]["primitives"][0]["indices"], g.doc["meshes"][1]["primitives"][0]["indices"]);
  EXPECT_EQ(out.doc["accessors"][accessors + 1]["count"], 6);
}

// Vertices whose weights sum to 0 take the nearest weighted vertex's weights, with one warning.
TEST(Scenes, ZeroWeightVerticesTakeTheirNearestNeighbours) {
  Glb g = fox();
  const json& prim = g.doc["meshes"][0]["primitives"][0];
  const json& acc = g.doc["accessors"][prim["attributes"]["WEIGHTS_0"].get<int>()];
  ASSERT_EQ(acc["componentType"], 5126);
  const json& view = g.doc["bufferViews"][acc["bufferView"].get<int>()];
  const std::size_t stride = view.value("byteStride", 16);
  const std::size_t base = view.value("byteOffset", 0) + acc.value("byteOffset", 0);
  ASSERT_EQ(acc["count"], 1728);
  for (std::size_t v = 0; v < 1728; v += 100) std::memset(&g.bin[base + v * stride], 0, 16);
  const Built b = build_both(write_glb(g, "zero_weights.glb"), 1);
  EXPECT_TRUE(has_warning(b, "mesh 0: 18 vertices with weights summing to 0 took the weights of their nearest weighted vertex"))
      << b.log;
}

}  // namespace
}  // namespace pm

namespace pm {
namespace {

// What the builder removes or cannot reach is named, one line per kind, on stderr and in --report.
TEST(Scenes, RemovedTrianglesAndAnUnreachableRatioAreNamed) {
  const std::string in = std::string(PM_SOURCE_DIR) + "/tests/data/odd/odd_degenerate_faces.glb";
  const Built b = pmbuild(in, test::temp_path("named_losses.glb"), " --ratio 0.01");
  ASSERT_EQ(b.status, 0) << b.log;
  EXPECT_TRUE(has_warning(b, "2 degenerate triangles (two corners on one vertex) removed: mesh 0 (2)")) << b.log;
  EXPECT_TRUE(has_warning(b, "the requested 1% of the triangles is below the coarsest level (3 triangles): mesh 0 stops at 4% (3 of 73 triangles)"))
      << b.log;
  EXPECT_EQ(b.report["warnings"].size(), 2u) << b.report["warnings"];
  // Quiet: the report still has them, stderr has nothing.
  const Built q = pmbuild(in, test::temp_path("named_losses_q.glb"), " --ratio 0.01 -q");
  EXPECT_EQ(q.log, "");
  EXPECT_EQ(q.report["warnings"], b.report["warnings"]);
}

}  // namespace
}  // namespace pm

namespace pm {
namespace {

// An animation without channels (exporters write them) is left out, never written as null.
TEST(Scenes, AnimationWithoutChannelsIsLeftOut) {
  Glb g = fox();
  const std::size_t clips = g.doc["animations"].size();
  json empty = {{"name", "empty"}, {"channels", json::array()}, {"samplers", json::array()}};
  g.doc["animations"].push_back(empty);
  const std::string in = write_glb(g, "empty_animation.glb");
  build_both(in, 1);
  const Glb out = read_glb(in + ".pm.glb");
  ASSERT_TRUE(out.doc["animations"].is_array()) << out.doc["animations"];
  EXPECT_EQ(out.doc["animations"].size(), clips);
  // The only animation empty: no "animations": null (build_both checks the validator).
  g.doc["animations"] = json::array({empty});
  const std::string only = write_glb(g, "only_empty_animation.glb");
  build_both(only, 1);
  EXPECT_FALSE(read_glb(only + ".pm.glb").doc.contains("animations"));
}

}  // namespace
}  // namespace pm
