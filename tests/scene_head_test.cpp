// load_scene_head: the Scene of a streamable container (format 3.x) from its JSON and the head of
// its BIN chunk, the PM primitives as metadata only, everything else as load_scene gives it.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pm/container.h"
#include "pm/gltf_import.h"
#include "pm/materials.h"
#include "pm/stream_reader.h"
#include "test_data.h"

namespace pm {
namespace {

std::vector<uint8_t> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(in), {});
}

// A streamable container of `input`, built once per name.
std::string streamable(const std::string& input, const std::string& name) {
  const std::string out = test::temp_path(name);
  std::string log;
  if (test::run_command(std::string("'") + PM_PMBUILD + "' -q -i '" + input + "' -o '" + out + "' --streamable", &log) != 0)
    throw std::runtime_error("pmbuild --streamable failed: " + log);
  return out;
}

// The file as the viewer sees it: the JSON and the BIN chunk located by the stream reader, the
// head's size from the JSON (scene_head_size).
struct Head {
  std::vector<uint8_t> file;
  std::string json;
  uint64_t bin_begin = 0, head = 0, splits_begin = 0;
  // The head alone, in a buffer of its own size (a read past it is a sanitizer error).
  std::unique_ptr<uint8_t[]> bytes;
  std::size_t size() const { return std::size_t(head); }
};

Head head_of(const std::string& path) {
  Head h;
  h.file = read_bytes(path);
  StreamReader reader;
  reader.feed(h.file.data(), h.file.size());
  EXPECT_FALSE(reader.failed()) << reader.error();
  h.json = std::string(reader.json());
  h.bin_begin = reader.bin_begin();
  h.splits_begin = reader.splits_begin();
  auto n = scene_head_size(h.json);
  EXPECT_TRUE(n) << n.error().message;
  h.head = n ? *n : 0;
  EXPECT_GT(h.head, 0u);
  // The layout: everything the head scene needs comes before the first split.
  EXPECT_LE(h.bin_begin + h.head, h.splits_begin);
  h.bytes = std::make_unique<uint8_t[]>(std::max<std::size_t>(h.size(), 1));
  std::memcpy(h.bytes.get(), h.file.data() + h.bin_begin, h.size());
  return h;
}

bool is_pm(const Container& c, const Primitive& p) {
  for (const ProgressiveMesh& d : c.domains)
    for (const PmPrimitive& pp : d.primitives)
      if (pp.mesh == p.mesh && pp.primitive == p.index) return true;
  return false;
}

void expect_head_matches_full(const std::string& input, const std::string& name) {
  const std::string path = streamable(input, name);
  const Head h = head_of(path);
  auto head = load_scene_head(h.json, h.bytes.get(), h.size(), path);
  ASSERT_TRUE(head) << head.error().message;
  auto full = load_container(path);
  ASSERT_TRUE(full) << full.error().message;
  const Scene& s = full->scene;
  ASSERT_EQ(head->nodes.size(), s.nodes.size());
  for (std::size_t i = 0; i < s.nodes.size(); ++i) {
    EXPECT_EQ(head->nodes[i].name, s.nodes[i].name);
    EXPECT_EQ(head->nodes[i].parent, s.nodes[i].parent);
  }
  ASSERT_EQ(head->skins.size(), s.skins.size());
  for (std::size_t i = 0; i < s.skins.size(); ++i) {
    EXPECT_EQ(head->skins[i].joints, s.skins[i].joints);
    EXPECT_EQ(head->skins[i].inverse_bind, s.skins[i].inverse_bind);
  }
  ASSERT_EQ(head->clips.size(), s.clips.size());
  for (std::size_t i = 0; i < s.clips.size(); ++i) {
    EXPECT_EQ(head->clips[i].name, s.clips[i].name);
    EXPECT_EQ(head->clips[i].channels.size(), s.clips[i].channels.size());
    EXPECT_EQ(head->clips[i].end, s.clips[i].end);
  }
  // Materials as the full load has them; the images (after the stream) not read.
  const SceneMaterials hm = scene_materials(*head), fm = scene_materials(s);
  EXPECT_EQ(hm.materials.size(), fm.materials.size());
  ASSERT_EQ(hm.images.size(), fm.images.size());
  for (std::size_t i = 0; i < fm.images.size(); ++i) {
    EXPECT_TRUE(hm.images[i].bytes.empty()) << "image " << i;
    EXPECT_FALSE(fm.images[i].bytes.empty()) << "image " << i;
  }
  ASSERT_EQ(head->primitives.size(), s.primitives.size());
  std::size_t pm_prims = 0;
  for (std::size_t i = 0; i < s.primitives.size(); ++i) {
    const Primitive &a = head->primitives[i], &b = s.primitives[i];
    EXPECT_EQ(a.mesh, b.mesh);
    EXPECT_EQ(a.index, b.index);
    EXPECT_EQ(a.material, b.material);
    EXPECT_EQ(a.skin, b.skin);
    EXPECT_EQ(a.node, b.node);
    if (is_pm(*full, b)) {  // metadata only
      ++pm_prims;
      EXPECT_TRUE(a.positions.empty());
      EXPECT_TRUE(a.indices.empty());
    } else {
      EXPECT_EQ(a.positions, b.positions);
      EXPECT_EQ(a.indices, b.indices);
    }
  }
  EXPECT_GT(pm_prims, 0u);
}

TEST(SceneHead, HandHeadGivesTheSceneWithoutThePmData) {
  expect_head_matches_full(test::asset("hand.glb"), "head_hand.glb");
}

TEST(SceneHead, FoxWithItsTextureAfterTheStream) {
  // Fox's image lies after the stream: the head scene has its material, not its bytes.
  expect_head_matches_full(test::test_model("Fox.glb"), "head_fox.glb");
}

TEST(SceneHead, ACutHeadIsAnErrorNeverACrash) {
  const std::string path = streamable(test::asset("hand.glb"), "head_cut.glb");
  const Head h = head_of(path);
  // The skin's inverse bind matrices and the clip's keys are in the head: without it, an error
  // naming what runs past the buffer.
  auto none = load_scene_head(h.json, h.bytes.get(), 0, path);
  EXPECT_FALSE(none);
  // One byte short of what scene_head_size says: the last view it reads runs past the head.
  auto short_one = load_scene_head(h.json, h.bytes.get(), h.size() - 1, path);
  ASSERT_FALSE(short_one);
  EXPECT_NE(short_one.error().message.find("runs past buffer 0"), std::string::npos) << short_one.error().message;
  std::size_t errors = 0;
  for (std::size_t cut = 0; cut < h.size(); cut += std::max<std::size_t>(1, h.size() / 97)) {
    auto copy = std::make_unique<uint8_t[]>(std::max<std::size_t>(cut, 1));
    std::memcpy(copy.get(), h.bytes.get(), cut);
    auto s = load_scene_head(h.json, copy.get(), cut, path);
    errors += !s;
    if (!s) {
      EXPECT_NE(s.error().message.find(path), std::string::npos) << s.error().message;
    }
  }
  EXPECT_GT(errors, 0u);
}

TEST(SceneHead, DamagedExtensionListsAreNamed) {
  const std::string path = streamable(test::asset("hand.glb"), "head_damaged.glb");
  const Head h = head_of(path);
  nlohmann::json doc = nlohmann::json::parse(h.json);
  auto& prims = doc["extensions"][kExtensionName]["domains"][0]["primitives"];
  ASSERT_TRUE(prims.is_array());
  {
    nlohmann::json bad = doc;
    bad["extensions"][kExtensionName]["domains"][0]["primitives"][0]["mesh"] = 999;
    auto s = load_scene_head(bad.dump(), h.bytes.get(), h.size(), path);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("mesh 999 does not exist"), std::string::npos) << s.error().message;
  }
  {
    nlohmann::json bad = doc;
    bad["extensions"][kExtensionName]["domains"][0]["primitives"][0]["primitive"] = "x";
    auto s = load_scene_head(bad.dump(), h.bytes.get(), h.size(), path);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("'primitive' is not a non-negative integer"), std::string::npos) << s.error().message;
  }
  {
    auto s = load_scene_head("{not json", h.bytes.get(), h.size(), path);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("not a JSON object"), std::string::npos) << s.error().message;
  }
  {  // a head longer than the buffer it claims to start
    nlohmann::json bad = doc;
    bad["buffers"][0]["byteLength"] = 4;
    auto s = load_scene_head(bad.dump(), h.bytes.get(), h.size(), path);
    ASSERT_FALSE(s);
    EXPECT_NE(s.error().message.find("longer than buffer 0"), std::string::npos) << s.error().message;
  }
}

}  // namespace
}  // namespace pm
