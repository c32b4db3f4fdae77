// An engine's side of skelpm: its own (minimal) GLB loader reads the SKELPM_progressive_mesh
// extension's buffer views and the PM primitives' vertex accessors into pm::ProgressiveMesh,
// which it hands to the runtime: validate(), SplitOrder, select_level(), LodState, Geomorph.
// Nothing here needs tinygltf or skelpm::gltf (docs/integration.md walks through it).
//
//   engine_runtime MODEL.pm.glb     (a container written by pmbuild)
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "pm/geomorph.h"
#include "pm/lod_state.h"
#include "pm/progressive_mesh.h"
#include "pm/select.h"
#include "pm/split_order.h"

namespace {

using nlohmann::json;

// The engine's glTF loader: a GLB's JSON chunk and BIN chunk, and typed reads of accessors and
// buffer views. (A real engine has its own; only what the runtime needs is shown.)
struct Glb {
  json doc;
  std::string bin;

  explicit Glb(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    uint32_t json_length = 0, bin_length = 0;
    if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0) throw std::runtime_error(path + ": not a GLB");
    std::memcpy(&json_length, bytes.data() + 12, 4);
    if (20 + std::size_t(json_length) > bytes.size()) throw std::runtime_error(path + ": truncated JSON chunk");
    doc = json::parse(bytes.substr(20, json_length));
    const std::size_t bin_at = 20 + std::size_t(json_length);
    if (bin_at + 8 <= bytes.size()) {
      std::memcpy(&bin_length, bytes.data() + bin_at, 4);
      bin = bytes.substr(bin_at + 8, bin_length);
    }
  }

  // A tightly packed buffer view of 32-bit values (every SKELPM array); -1 is an empty array.
  template <class T>
  std::vector<T> view(int index, std::size_t count) const {
    std::vector<T> out(count);
    if (index < 0 || count == 0) return out;
    const json& v = doc["bufferViews"][std::size_t(index)];
    const std::size_t offset = v.value("byteOffset", 0), length = v["byteLength"];
    if (length != count * sizeof(T) || offset + length > bin.size()) throw std::runtime_error("bad buffer view");
    std::memcpy(out.data(), bin.data() + offset, length);
    return out;
  }

  // Accessor `index` as floats, `components` per element (float, or unsigned byte / short for
  // joints, the component types pmbuild writes).
  std::vector<float> accessor(int index, int components) const {
    const json& a = doc["accessors"][std::size_t(index)];
    const json& v = doc["bufferViews"][std::size_t(a["bufferView"])];
    const std::size_t count = a["count"], type = a["componentType"];
    const std::size_t size = type == 5126 ? 4 : type == 5123 ? 2 : 1;
    const std::size_t stride = v.value("byteStride", std::size_t(components) * size);
    const std::size_t base = std::size_t(v.value("byteOffset", 0)) + std::size_t(a.value("byteOffset", 0));
    std::vector<float> out(count * std::size_t(components));
    for (std::size_t i = 0; i < count; ++i)
      for (int c = 0; c < components; ++c) {
        const char* p = bin.data() + base + i * stride + std::size_t(c) * size;
        float x = 0;
        if (type == 5126) std::memcpy(&x, p, 4);
        else if (type == 5123) { uint16_t s; std::memcpy(&s, p, 2); x = s; }
        else x = float(uint8_t(*p));
        out[i * std::size_t(components) + std::size_t(c)] = x;
      }
    return out;
  }
};

// One domain of the extension: the PM primitives' vertices (every wedge, in PM order) and the
// stream's arrays, exactly as docs/format.md lays them out.
pm::ProgressiveMesh read_domain(const Glb& g, const json& d) {
  pm::ProgressiveMesh m;
  m.skin = d["skin"];
  m.influence_sets = d["influenceSets"];
  const std::size_t splits = d["vsplitCount"];
  std::size_t wedges = 0, faces = 0, base_faces = 0;
  for (const json& p : d["primitives"]) {
    const json& prim = g.doc["meshes"][std::size_t(p["mesh"])]["primitives"][std::size_t(p["primitive"])];
    const json& attr = prim["attributes"];
    pm::PmPrimitive pp;
    pp.mesh = p["mesh"];
    pp.primitive = p["primitive"];
    pp.material = prim.value("material", -1);
    const std::vector<float> pos = g.accessor(attr["POSITION"], 3);
    pp.wedge_begin = uint32_t(wedges);
    pp.wedge_count = uint32_t(pos.size() / 3);
    pp.face_begin = uint32_t(faces);
    pp.face_count = uint32_t(std::size_t(g.doc["accessors"][std::size_t(prim["indices"])]["count"]) / 3);
    pp.base_wedges = p["baseWedges"];
    pp.base_faces = p["baseFaces"];
    for (std::size_t i = 0; i < pos.size(); i += 3) m.positions.push_back({pos[i], pos[i + 1], pos[i + 2]});
    if (attr.contains("NORMAL")) {
      const std::vector<float> n = g.accessor(attr["NORMAL"], 3);
      for (std::size_t i = 0; i < n.size(); i += 3) m.normals.push_back({n[i], n[i + 1], n[i + 2]});
    }
    if (m.influence_sets > 0) {
      std::vector<std::vector<float>> js, ws;
      for (int s = 0; s < m.influence_sets; ++s) {
        js.push_back(g.accessor(attr["JOINTS_" + std::to_string(s)], 4));
        ws.push_back(g.accessor(attr["WEIGHTS_" + std::to_string(s)], 4));
      }
      for (std::size_t w = 0; w < pp.wedge_count; ++w) {
        pm::JointSet j{};
        pm::WeightSet x{};
        for (int s = 0; s < m.influence_sets; ++s)
          for (int k = 0; k < 4; ++k) {
            j[std::size_t(4 * s + k)] = uint16_t(js[std::size_t(s)][4 * w + std::size_t(k)]);
            x[std::size_t(4 * s + k)] = ws[std::size_t(s)][4 * w + std::size_t(k)];
          }
        m.joints.push_back(j);
        m.weights.push_back(x);
      }
    }
    wedges += pp.wedge_count;
    faces += pp.face_count;
    base_faces += pp.base_faces;
    m.primitives.push_back(pp);
  }
  m.base_indices = g.view<uint32_t>(d["baseIndices"], 3 * base_faces);
  m.corner_offsets = g.view<uint32_t>(d["cornerOffsets"], splits + 1);
  const std::vector<uint32_t> corners = g.view<uint32_t>(d["corners"], 3 * std::size_t(m.corner_offsets.back()));
  for (std::size_t c = 0; c < corners.size(); c += 3) m.corners.push_back({corners[c], corners[c + 1], corners[c + 2]});
  m.face_offsets = g.view<uint32_t>(d["faceOffsets"], splits + 1);
  m.face_wedges = g.view<uint32_t>(d["faces"], 3 * std::size_t(m.face_offsets.back()));
  m.errors = g.view<float>(d["errors"], splits);  // world units (format 2.0)
  m.parent = g.view<uint32_t>(d["parents"], wedges);
  return m;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: engine_runtime MODEL.pm.glb\n");
    return 2;
  }
  try {
    const Glb g(argv[1]);
    const json& ext = g.doc.at("extensions").at("SKELPM_progressive_mesh");
    std::vector<pm::ProgressiveMesh> domains;
    for (const json& d : ext.at("domains")) {
      domains.push_back(read_domain(g, d));
      // Untrusted data: nothing walks a stream that has not passed validate().
      auto ok = pm::validate(domains.back());
      if (!ok) throw std::runtime_error(ok.error().message);
    }

    // One split order and one pixel budget for the whole model.
    const pm::SplitOrder order(domains);
    std::vector<pm::LodState> lods;
    for (const pm::ProgressiveMesh& d : domains) lods.emplace_back(d);
    std::vector<pm::Geomorph> morphs;
    for (std::size_t i = 0; i < domains.size(); ++i) morphs.emplace_back(domains[i], lods[i]);

    pm::SelectOptions select;  // tau 1 px, 720 px viewport, 45 degrees
    std::size_t level = 0, previous_tris = 0;
    bool monotone = true;
    for (float distance : {100.0f, 10.0f, 1.0f, 0.1f}) {  // the camera approaches
      level = pm::select_level(order, distance, select, level);
      for (std::size_t i = 0; i < domains.size(); ++i) {
        morphs[i].set_target(order.domain_level(i, level));
        morphs[i].finish();  // a frame loop would call update(dt) and upload dirty() ranges
      }
      std::size_t tris = 0;
      for (const pm::LodState& l : lods) tris += l.triangle_count();
      std::printf("engine_runtime: distance %g: model level %zu of %zu, %zu triangles\n", double(distance), level,
                  order.max_level(), tris);
      monotone = monotone && tris >= previous_tris && tris == order.triangles(level);
      previous_tris = tris;
    }
    // At the finest level every domain draws its primitives' own index buffers.
    for (std::size_t i = 0; i < domains.size(); ++i) lods[i].set_level(domains[i].vsplit_count());
    std::size_t finest = 0;
    for (const pm::LodState& l : lods) finest += l.triangle_count();
    std::printf("engine_runtime: %zu domain(s), %zu -> %zu triangles\n", domains.size(), order.triangles(0), finest);
    return monotone && finest == order.triangles(order.max_level()) && order.triangles(0) < finest ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "engine_runtime: %s\n", e.what());
    return 1;
  }
}
