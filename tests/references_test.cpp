// Nothing the writer keeps is renumbered: indices inside extensions (EXT_mesh_gpu_instancing,
// KHR_materials_variants, KHR_lights_punctual) and extras resolve to the same data after pmbuild,
// and images stay where a viewer of the output finds them.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "gltf_text.h"
#include "test_data.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace pm {
namespace {

using test::GltfText;

const std::string kPng(
    "\x89\x50\x4e\x47\x0d\x0a\x1a\x0a\x00\x00\x00\x0d\x49\x48\x44\x52\x00\x00\x00\x01\x00\x00\x00\x01\x08\x02\x00"
    "\x00\x00\x90\x77\x53\xde\x00\x00\x00\x0c\x49\x44\x41\x54\x78\x9c\x63\xf8\xcf\xc0\x00\x00\x03\x01\x01\x00\xc9"
    "\xfe\x92\xef\x00\x00\x00\x00\x49\x45\x4e\x44\xae\x42\x60\x82",
    69);

struct Document {
  json doc;
  std::string bin;     // the GLB's BIN chunk, or the single data-URI / external buffer of a .gltf
  std::string folder;  // for external files
};

std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

std::string unbase64(const std::string& text) {
  std::string out;
  uint32_t acc = 0;
  int bits = 0;
  for (char c : text) {
    const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    const char* at = std::strchr(digits, c);
    if (c == '=' || !at || !c) continue;
    acc = (acc << 6) | uint32_t(at - digits);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(char((acc >> bits) & 0xff));
    }
  }
  return out;
}

Document read_document(const std::string& path) {
  const std::string bytes = read_bytes(path);
  Document d;
  d.folder = fs::path(path).parent_path().string();
  if (bytes.compare(0, 4, "glTF") == 0) {
    uint32_t json_length = 0, bin_length = 0;
    std::memcpy(&json_length, bytes.data() + 12, 4);
    d.doc = json::parse(bytes.substr(20, json_length));
    const std::size_t bin_at = 20 + ((json_length + 3) & ~3u);
    if (bin_at + 8 <= bytes.size()) {
      std::memcpy(&bin_length, bytes.data() + bin_at, 4);
      d.bin = bytes.substr(bin_at + 8, bin_length);
    }
  } else {
    d.doc = json::parse(bytes);
    const std::string uri = d.doc["buffers"][0]["uri"];
    d.bin = uri.rfind("data:", 0) == 0 ? unbase64(uri.substr(uri.find(',') + 1)) : read_bytes(d.folder + "/" + uri);
  }
  return d;
}

std::string view_bytes(const Document& d, int view) {
  const json& v = d.doc["bufferViews"][view];
  return d.bin.substr(v.value("byteOffset", 0), v["byteLength"].get<std::size_t>());
}

// A tightly packed float accessor's values.
std::vector<float> floats(const Document& d, int accessor) {
  const json& a = d.doc["accessors"][accessor];
  EXPECT_EQ(a["componentType"], 5126);
  const int width = a["type"] == "SCALAR" ? 1 : a["type"] == "VEC3" ? 3 : 4;
  const std::string bytes = view_bytes(d, a["bufferView"]).substr(a.value("byteOffset", 0));
  std::vector<float> out(a["count"].get<std::size_t>() * width);
  std::memcpy(out.data(), bytes.data(), out.size() * sizeof(float));
  return out;
}

std::string image_bytes(const Document& d, int image) {
  const json& i = d.doc["images"][image];
  if (i.contains("bufferView")) return view_bytes(d, i["bufferView"]);
  const std::string uri = i["uri"];
  if (uri.rfind("data:", 0) == 0) return unbase64(uri.substr(uri.find(',') + 1));
  std::string path;  // the URI percent-decoded (only %20 occurs here)
  for (std::size_t k = 0; k < uri.size(); ++k)
    if (uri.compare(k, 3, "%20") == 0) {
      path += ' ';
      k += 2;
    } else {
      path += uri[k];
    }
  return read_bytes(d.folder + "/" + path);
}

int pmbuild(const std::string& args, std::string* log) {
  return test::run_command(std::string("'") + PM_PMBUILD + "' " + args, log);
}

void expect_validator_clean(const std::string& path) {
  std::string log;
  EXPECT_EQ(test::run_command("'" PM_SOURCE_DIR "/scripts/validate_gltf.sh' '" + path + "'", &log), 0) << log;
}

// A 12 x 12 static grid (simplifiable) instanced three times by EXT_mesh_gpu_instancing, with two
// material variants, a punctual light, a texture and extras naming an accessor. The instancing
// accessors come after the mesh's, so renumbering the accessors would move them. `image` is the
// images[0] JSON object.
std::string scene_with_extensions(const std::string& image) {
  GltfText g;
  const int n = 12;
  std::vector<float> pos, nrm, uv;
  std::vector<uint16_t> idx;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) {
      const float h = 0.1f * std::sin(float(x)) * std::cos(float(y));
      pos.insert(pos.end(), {float(x) / n, float(y) / n, h});
      nrm.insert(nrm.end(), {0.0f, 0.0f, 1.0f});
      uv.insert(uv.end(), {float(x) / n, float(y) / n});
    }
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const uint16_t a = uint16_t(y * (n + 1) + x), b = uint16_t(a + 1), c = uint16_t(a + n + 1), d = uint16_t(c + 1);
      idx.insert(idx.end(), {a, b, d, a, d, c});
    }
  float lo = pos[2], hi = pos[2];
  for (std::size_t k = 2; k < pos.size(); k += 3) {
    lo = std::min(lo, pos[k]);
    hi = std::max(hi, pos[k]);
  }
  char range[128];
  std::snprintf(range, sizeof range, ",\"min\":[0,0,%.9g],\"max\":[1,1,%.9g]", lo, hi);
  const int p = g.data(pos, GltfText::kFloat, "VEC3", range);
  const int nr = g.floats(nrm, "VEC3");
  const int t = g.floats(uv, "VEC2");
  const int i = g.data(idx, GltfText::kUShort, "SCALAR");
  const int translations = g.floats({0, 0, 0, 2, 0, 0, 4, 0, 0}, "VEC3");
  const int scales = g.floats({1, 1, 1, 0.5f, 0.5f, 0.5f, 2, 2, 2}, "VEC3");
  const int marker = g.floats({7, 8, 9}, "VEC3");
  auto s = [](int k) { return std::to_string(k); };
  return g.json(
      "\"extensionsUsed\":[\"EXT_mesh_gpu_instancing\",\"KHR_materials_variants\",\"KHR_lights_punctual\"],"
      "\"extensions\":{\"KHR_materials_variants\":{\"variants\":[{\"name\":\"red\"},{\"name\":\"blue\"}]},"
      "\"KHR_lights_punctual\":{\"lights\":[{\"type\":\"point\",\"color\":[1,0.5,0.25],\"intensity\":3}]}},"
      "\"images\":[" + image + "],\"textures\":[{\"source\":0}],"
      "\"materials\":[{\"name\":\"plain\",\"pbrMetallicRoughness\":{\"baseColorTexture\":{\"index\":0}}},"
      "{\"name\":\"red\",\"pbrMetallicRoughness\":{\"baseColorFactor\":[1,0,0,1]}},"
      "{\"name\":\"blue\",\"pbrMetallicRoughness\":{\"baseColorFactor\":[0,0,1,1]}}],"
      "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":" + s(p) + ",\"NORMAL\":" + s(nr) +
      ",\"TEXCOORD_0\":" + s(t) + "},\"indices\":" + s(i) + ",\"material\":0,"
      "\"extensions\":{\"KHR_materials_variants\":{\"mappings\":[{\"material\":1,\"variants\":[0]},"
      "{\"material\":2,\"variants\":[1]}]}}}]}],"
      "\"nodes\":[{\"mesh\":0,\"extras\":{\"markerAccessor\":" + s(marker) + "},"
      "\"extensions\":{\"EXT_mesh_gpu_instancing\":{\"attributes\":{\"TRANSLATION\":" + s(translations) +
      ",\"SCALE\":" + s(scales) + "}}}},"
      "{\"translation\":[0,0,2],\"extensions\":{\"KHR_lights_punctual\":{\"light\":0}}}],"
      "\"scene\":0,\"scenes\":[{\"nodes\":[0,1]}]");
}

// Every reference the input makes through an extension or extras names the same data in `out`.
void expect_same_references(const Document& in, const Document& out) {
  const json& inst_in = in.doc["nodes"][0]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"];
  const json& inst_out = out.doc["nodes"][0]["extensions"]["EXT_mesh_gpu_instancing"]["attributes"];
  for (const char* attribute : {"TRANSLATION", "SCALE"})
    EXPECT_EQ(floats(out, inst_out[attribute]), floats(in, inst_in[attribute])) << attribute;
  EXPECT_EQ(floats(out, out.doc["nodes"][0]["extras"]["markerAccessor"]),
            floats(in, in.doc["nodes"][0]["extras"]["markerAccessor"]));
  const json& map_out = out.doc["meshes"][0]["primitives"][0]["extensions"]["KHR_materials_variants"]["mappings"];
  const json& map_in = in.doc["meshes"][0]["primitives"][0]["extensions"]["KHR_materials_variants"]["mappings"];
  ASSERT_EQ(map_out.size(), map_in.size());
  for (std::size_t k = 0; k < map_in.size(); ++k) {
    EXPECT_EQ(out.doc["materials"][map_out[k]["material"].get<int>()], in.doc["materials"][map_in[k]["material"].get<int>()]);
    EXPECT_EQ(out.doc["extensions"]["KHR_materials_variants"]["variants"][map_out[k]["variants"][0].get<int>()],
              in.doc["extensions"]["KHR_materials_variants"]["variants"][map_in[k]["variants"][0].get<int>()]);
  }
  const int light_in = in.doc["nodes"][1]["extensions"]["KHR_lights_punctual"]["light"];
  const int light_out = out.doc["nodes"][1]["extensions"]["KHR_lights_punctual"]["light"];
  EXPECT_EQ(out.doc["extensions"]["KHR_lights_punctual"]["lights"][light_out],
            in.doc["extensions"]["KHR_lights_punctual"]["lights"][light_in]);
  const int tex_out = out.doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"];
  EXPECT_EQ(image_bytes(out, out.doc["textures"][tex_out]["source"]), kPng);
}

TEST(References, ExtensionsAndExtrasKeepPointingAtTheSameData) {
  const std::string in = test::temp_path("extensions.gltf");
  {
    std::ofstream(in, std::ios::binary)
        << scene_with_extensions("{\"uri\":\"data:image/png;base64," + test::base64(kPng) + "\"}");
  }
  expect_validator_clean(in);
  const Document input = read_document(in);
  for (const std::string& args : {std::string(""), std::string(" --ratio 0.25"), std::string(" --lods 0.5")}) {
    for (const char* ext : {".glb", ".gltf"}) {
      SCOPED_TRACE(args + " " + ext);
      const std::string out = test::temp_path("extensions_out" + std::to_string(args.size()) + ext);
      std::string log;
      ASSERT_EQ(pmbuild("-q -i '" + in + "' -o '" + out + "'" + args, &log), 0) << log;
      expect_validator_clean(out);
      const Document output = read_document(out);
      // The embedded image stays embedded: in the buffer, not a file and not a dangling view.
      EXPECT_TRUE(output.doc["images"][0].contains("bufferView")) << output.doc["images"][0];
      expect_same_references(input, output);
    }
  }
}

TEST(References, ExternalImagesAreEmbeddedOrFoundFromTheOutputsFolder) {
  const fs::path src = fs::path(test::temp_path("images_src")), dst = fs::path(test::temp_path("images_dst"));
  fs::create_directories(src / "tex dir");
  fs::create_directories(dst);
  { std::ofstream(src / "tex dir" / "grid.png", std::ios::binary) << kPng; }
  const std::string in = (src / "model.gltf").string();
  { std::ofstream(in, std::ios::binary) << scene_with_extensions("{\"uri\":\"tex%20dir/grid.png\"}"); }
  expect_validator_clean(in);
  std::string log;
  const std::string glb = (dst / "model.glb").string(), gltf = (dst / "model.gltf").string();
  ASSERT_EQ(pmbuild("-q -i '" + in + "' -o '" + glb + "'", &log), 0) << log;
  ASSERT_EQ(pmbuild("-q -i '" + in + "' -o '" + gltf + "' --ratio 0.5", &log), 0) << log;
  const Document as_glb = read_document(glb), as_gltf = read_document(gltf);
  EXPECT_TRUE(as_glb.doc["images"][0].contains("bufferView")) << as_glb.doc["images"][0];
  EXPECT_EQ(as_gltf.doc["images"][0]["uri"], "../images_src/tex%20dir/grid.png");
  const Document input = read_document(in);
  expect_same_references(input, as_glb);
  expect_same_references(input, as_gltf);
  expect_validator_clean(glb);
  expect_validator_clean(gltf);
}

}  // namespace
}  // namespace pm
