// Reading the container written by container_write.cpp (docs/format.md). Everything in the
// extension is untrusted: every count and index is checked before it is used.
#include <bit>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <sstream>

#include <tiny_gltf.h>

#include "pm/container.h"
#include "pm/gltf_import.h"
#include "import_internal.h"
#include "source_document.h"
#include "pm/stream_reader.h"
#include "pm/wedge_attributes.h"

namespace pm {
namespace {

static_assert(std::endian::native == std::endian::little, "the container's binary arrays are read as in memory");

using Value = tinygltf::Value;

template <class... Args>
[[noreturn]] void fail(const Args&... parts) {
  std::ostringstream s;
  (s << ... << parts);
  throw Failure(s.str());
}

const Value* member(const Value& object, const char* key) {
  if (!object.IsObject() || !object.Has(key)) return nullptr;
  return &object.Get(key);
}

const Value& required(const Value& object, const char* key, const std::string& where) {
  const Value* v = member(object, key);
  if (!v) fail(where, ".", key, ": missing");
  return *v;
}

int as_int(const Value& v, const std::string& where) {
  if (v.IsInt()) return v.GetNumberAsInt();
  if (v.IsReal()) {
    double d = v.GetNumberAsDouble();
    if (std::isfinite(d) && d == std::floor(d) && std::abs(d) <= 2147483647.0) return int(d);
  }
  fail(where, ": not an integer");
}

int get_int(const Value& object, const char* key, const std::string& where, int lo, int hi) {
  const std::string field = where + "." + key;
  int x = as_int(required(object, key, where), field);
  if (x < lo || x > hi) fail(field, ": ", x, " out of range [", lo, ", ", hi, "]");
  return x;
}

float get_float(const Value& object, const char* key, const std::string& where) {
  const Value& v = required(object, key, where);
  if (!v.IsNumber() || !std::isfinite(v.GetNumberAsDouble())) fail(where, ".", key, ": not a finite number");
  return float(v.GetNumberAsDouble());
}

// A tinygltf quirk: empty JSON arrays and objects are dropped on parse, so an absent array
// field reads as empty.
const Value::Array& optional_array(const Value& object, const char* key, const std::string& where) {
  static const Value::Array empty;
  const Value* v = member(object, key);
  if (!v) return empty;
  if (!v->IsArray()) fail(where, ".", key, ": not an array");
  return v->Get<Value::Array>();
}

constexpr int kIntMax = 0x7fffffff;

class Reader {
 public:
  explicit Reader(const tinygltf::Model& model) : m_(model) {}

  // The 32-bit array in the bufferView named by object[key], which must hold exactly `count`
  // items (-1: no bufferView, only for an empty array).
  template <class T>
  std::vector<T> array(const Value& object, const char* key, const std::string& where, uint64_t count) {
    static_assert(sizeof(T) == 4);
    const std::string field = where + "." + key;
    int index = as_int(required(object, key, where), field);
    if (index == -1) {
      if (count != 0) fail(field, ": no bufferView (-1) for ", count, " values");
      return {};
    }
    if (index < 0 || std::size_t(index) >= m_.bufferViews.size())
      fail(field, ": bufferView ", index, " out of range (", m_.bufferViews.size(), " bufferViews)");
    const tinygltf::BufferView& view = m_.bufferViews[index];
    if (view.buffer < 0 || std::size_t(view.buffer) >= m_.buffers.size())
      fail(field, ": bufferView ", index, " names buffer ", view.buffer, ", out of range");
    if (view.byteStride != 0 && view.byteStride != 4)
      fail(field, ": bufferView ", index, " has byteStride ", view.byteStride, " (must be tightly packed)");
    const auto& data = m_.buffers[view.buffer].data;
    if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset)
      fail(field, ": bufferView ", index, " runs past the end of buffer ", view.buffer);
    if (uint64_t(view.byteLength) != 4 * count)
      fail(field, ": bufferView ", index, " has ", view.byteLength, " bytes, expected 4 * ", count);
    std::vector<T> out(count);
    if (count) std::memcpy(out.data(), data.data() + view.byteOffset, 4 * count);
    return out;
  }

 private:
  const tinygltf::Model& m_;
};

PoseSpec parse_pose(const Value& v, const std::string& where, const Scene& scene) {
  if (!v.IsObject()) fail(where, ": not an object");
  const Value& kind = required(v, "kind", where);
  if (!kind.IsString()) fail(where, ".kind: not a string");
  const std::string k = kind.Get<std::string>();
  PoseSpec pose;
  if (k == "bind") {
    pose.kind = PoseSpec::Kind::kBind;
  } else if (k == "frame") {
    pose.kind = PoseSpec::Kind::kFrame;
    pose.clip = get_int(v, "clip", where, 0, int(scene.clips.size()) - 1);
    pose.time = get_float(v, "time", where);
  } else if (k == "extreme") {
    std::size_t joints = 0;
    for (const Skin& s : scene.skins) joints = std::max(joints, s.joints.size());
    pose.kind = PoseSpec::Kind::kExtreme;
    pose.joint = get_int(v, "joint", where, -1, int(std::min<std::size_t>(joints, kIntMax)) - 1);
    pose.axis = get_int(v, "axis", where, 0, 2);
    pose.angle = get_float(v, "angle", where);
  } else if (k == "morph") {
    pose.kind = PoseSpec::Kind::kMorph;
    pose.target = get_int(v, "target", where, 0, kIntMax - 1);
  } else {
    fail(where, ".kind: unknown pose kind '", k, "'");
  }
  return pose;
}

ProgressiveMesh parse_domain(const Value& v, const std::string& where, const Scene& scene, Reader& reader,
                             std::set<std::pair<int, int>>& claimed,
                             const std::map<std::pair<int, int>, const Primitive*>& imported) {
  if (!v.IsObject()) fail(where, ": not an object");
  const tinygltf::Model& model = scene.source->model;
  ProgressiveMesh pm;
  pm.skin = get_int(v, "skin", where, -1, int(scene.skins.size()) - 1);
  const int splits = get_int(v, "vsplitCount", where, 0, kIntMax - 1);
  pm.influence_sets = get_int(v, "influenceSets", where, 0, kMaxInfluenceSets);

  const Value& prims = required(v, "primitives", where);
  if (!prims.IsArray() || prims.ArrayLen() == 0) fail(where, ".primitives: not a non-empty array");
  uint64_t wedges = 0, faces = 0, base_faces = 0;
  std::vector<const Primitive*> sources;
  for (std::size_t i = 0; i < prims.ArrayLen(); ++i) {
    const std::string pw = where + ".primitives[" + std::to_string(i) + "]";
    const Value& pv = prims.Get(int(i));
    if (!pv.IsObject()) fail(pw, ": not an object");
    PmPrimitive p;
    p.mesh = get_int(pv, "mesh", pw, 0, int(model.meshes.size()) - 1);
    p.primitive = get_int(pv, "primitive", pw, 0, int(model.meshes[p.mesh].primitives.size()) - 1);
    if (!claimed.insert({p.mesh, p.primitive}).second)
      fail(pw, ": mesh ", p.mesh, " primitive ", p.primitive, " is listed twice");
    const auto found = imported.find({p.mesh, p.primitive});
    const Primitive* src = found == imported.end() ? nullptr : found->second;
    if (!src) fail(pw, ": mesh ", p.mesh, " primitive ", p.primitive, " was not imported (not a triangle primitive instanced by a node?)");
    if (src->indices.size() % 3 != 0) fail(pw, ": ", src->indices.size(), " indices, not whole triangles");
    if (src->skin != pm.skin) fail(pw, ": the primitive is skinned with skin ", src->skin, ", the domain says ", pm.skin);
    if (src->influence_sets != pm.influence_sets)
      fail(pw, ": the primitive has ", src->influence_sets, " joint sets, the domain says ", pm.influence_sets);
    const std::size_t n = src->positions.size();
    // All primitives of a domain carry normals (uvs), or none does.
    const bool first = i == 0;
    if (!first && (src->normals.empty() != pm.normals.empty()))
      fail(pw, ": normals present in some primitives of the domain but not in others");
    if (!first && (src->uvs.empty() != pm.uvs.empty()))
      fail(pw, ": TEXCOORD_0 present in some primitives of the domain but not in others");
    if ((!src->normals.empty() && src->normals.size() != n) || (!src->uvs.empty() && src->uvs.size() != n) ||
        (pm.influence_sets > 0 && (src->joints.size() != n || src->weights.size() != n)))
      fail(pw, ": attribute counts differ from the POSITION count ", n);
    p.material = src->material;
    p.wedge_begin = uint32_t(wedges);
    p.wedge_count = uint32_t(n);
    p.face_begin = uint32_t(faces);
    p.face_count = uint32_t(src->indices.size() / 3);
    p.base_wedges = uint32_t(get_int(pv, "baseWedges", pw, 0, int(std::min<std::size_t>(n, kIntMax))));
    p.base_faces = uint32_t(get_int(pv, "baseFaces", pw, 0, int(std::min<std::size_t>(p.face_count, kIntMax))));
    wedges += n;
    faces += p.face_count;
    base_faces += p.base_faces;
    if (wedges > 0xffffffffull || 3 * faces > 0xffffffffull) fail(pw, ": the domain has more than 2^32 wedges or corners");
    pm.positions.insert(pm.positions.end(), src->positions.begin(), src->positions.end());
    pm.normals.insert(pm.normals.end(), src->normals.begin(), src->normals.end());
    pm.uvs.insert(pm.uvs.end(), src->uvs.begin(), src->uvs.end());
    if (pm.influence_sets > 0) {
      pm.joints.insert(pm.joints.end(), src->joints.begin(), src->joints.end());
      pm.weights.insert(pm.weights.end(), src->weights.begin(), src->weights.end());
    }
    pm.primitives.push_back(p);
    sources.push_back(src);
  }

  // Every other attribute and morph delta of the PM primitives is in PM order (format 1.1).
  const detail::AttributeLayout layout = detail::attribute_layout(sources);
  pm.attributes = layout.slots;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    const std::vector<int> from = detail::attribute_sources(layout, *sources[i]);
    for (int f : from) pm.primitives[i].has_attribute.push_back(f >= 0);
    for (std::size_t w = 0; w < sources[i]->positions.size(); ++w) {
      const std::vector<float> x = detail::gather_attributes(layout, *sources[i], from, w);
      for (std::size_t a = 0; a < layout.slots.size(); ++a)
        pm.attributes[a].values.insert(pm.attributes[a].values.end(), x.begin() + layout.offset[a],
                                       x.begin() + layout.offset[a] + layout.slots[a].components);
    }
  }

  pm.base_indices = reader.array<uint32_t>(v, "baseIndices", where, 3 * base_faces);
  pm.corner_offsets = reader.array<uint32_t>(v, "cornerOffsets", where, uint64_t(splits) + 1);
  std::vector<uint32_t> corners = reader.array<uint32_t>(v, "corners", where, 3 * uint64_t(pm.corner_offsets.back()));
  pm.corners.resize(corners.size() / 3);
  for (std::size_t c = 0; c < pm.corners.size(); ++c)
    pm.corners[c] = CornerChange{corners[3 * c], corners[3 * c + 1], corners[3 * c + 2]};
  pm.face_offsets = reader.array<uint32_t>(v, "faceOffsets", where, uint64_t(splits) + 1);
  pm.face_wedges = reader.array<uint32_t>(v, "faces", where, 3 * uint64_t(pm.face_offsets.back()));
  pm.errors = reader.array<float>(v, "errors", where, uint64_t(splits));
  if (v.Has("costs")) pm.costs = reader.array<float>(v, "costs", where, uint64_t(splits));  // 2.3
  pm.parent = reader.array<uint32_t>(v, "parents", where, wedges);

  auto valid = validate(pm);
  if (!valid) fail(where, ": ", valid.error().message);

  // The primitives' own index buffers must be the finest level, or a viewer that ignores the
  // extension would show a different mesh from the stream's last level.
  LevelMesh finest = level_mesh(pm, pm.vsplit_count());
  for (std::size_t i = 0; i < pm.primitives.size(); ++i) {
    const PmPrimitive& p = pm.primitives[i];
    const Primitive* src = sources[i];
    const uint32_t* level = finest.indices.data() + 3 * std::size_t(p.face_begin);
    for (std::size_t c = 0; c < src->indices.size(); ++c)
      if (level[c] - p.wedge_begin != src->indices[c])
        fail(where, ".primitives[", i, "]: the finest level has wedge ", level[c] - p.wedge_begin, " at corner ", c,
             ", the primitive's indices accessor has ", src->indices[c]);
  }
  return pm;
}

// The bytes of bufferView `index` (a stream section: any length, tightly packed).
std::pair<const unsigned char*, std::size_t> view_bytes(const tinygltf::Model& m, int index, const std::string& field) {
  if (index < 0 || std::size_t(index) >= m.bufferViews.size())
    fail(field, ": bufferView ", index, " out of range (", m.bufferViews.size(), " bufferViews)");
  const tinygltf::BufferView& view = m.bufferViews[index];
  if (view.buffer != 0 || m.buffers.empty()) fail(field, ": bufferView ", index, " is not in buffer 0");
  if (view.byteStride != 0) fail(field, ": bufferView ", index, " has a byteStride");
  const auto& data = m.buffers[0].data;
  if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset)
    fail(field, ": bufferView ", index, " runs past the end of buffer 0");
  return {data.data() + view.byteOffset, view.byteLength};
}

// The PM primitive's scene entry as a container's reader hands it out (every wedge of the PM, in
// PM order; indices the finest level, local ids), from the domain.
void fill_primitive(Primitive& out, const ProgressiveMesh& pm, std::size_t p, const LevelMesh& finest) {
  const PmPrimitive& prim = pm.primitives[p];
  const std::size_t b = prim.wedge_begin, n = prim.wedge_count;
  auto slice = [&](const auto& from, auto& to) {
    to.clear();
    if (!from.empty()) to.assign(from.begin() + std::ptrdiff_t(b), from.begin() + std::ptrdiff_t(b + n));
  };
  slice(pm.positions, out.positions);
  slice(pm.normals, out.normals);
  slice(pm.uvs, out.uvs);
  slice(pm.joints, out.joints);
  slice(pm.weights, out.weights);
  out.influence_sets = pm.influence_sets;
  out.skin = pm.skin;
  out.attributes.clear();
  for (std::size_t a = 0; a < pm.attributes.size(); ++a) {
    if (a < prim.has_attribute.size() && !prim.has_attribute[a]) continue;
    VertexAttribute attr = pm.attributes[a];
    const std::size_t k = std::size_t(attr.components);
    attr.values.assign(pm.attributes[a].values.begin() + std::ptrdiff_t(b * k),
                       pm.attributes[a].values.begin() + std::ptrdiff_t((b + n) * k));
    out.attributes.push_back(std::move(attr));
  }
  out.indices.resize(3 * std::size_t(finest.active_faces[p]));
  const uint32_t* level = finest.indices.data() + 3 * std::size_t(prim.face_begin);
  for (std::size_t c = 0; c < out.indices.size(); ++c) out.indices[c] = level[c] - prim.wedge_begin;
}

// The scene entry of every PM primitive, found and checked against its domain.
std::vector<Primitive*> domain_sources(Scene& scene, const ProgressiveMesh& pm, const std::string& where,
                                       std::set<std::pair<int, int>>& claimed) {
  std::vector<Primitive*> out;
  for (std::size_t i = 0; i < pm.primitives.size(); ++i) {
    const PmPrimitive& p = pm.primitives[i];
    const std::string pw = where + ".primitives[" + std::to_string(i) + "]";
    if (!claimed.insert({p.mesh, p.primitive}).second)
      fail(pw, ": mesh ", p.mesh, " primitive ", p.primitive, " is listed twice");
    Primitive* src = nullptr;
    for (Primitive& sp : scene.primitives)
      if (sp.mesh == p.mesh && sp.index == p.primitive) src = &sp;
    if (!src) fail(pw, ": mesh ", p.mesh, " primitive ", p.primitive, " was not imported (not a triangle primitive instanced by a node?)");
    if (src->skin != pm.skin) fail(pw, ": the primitive is skinned with skin ", src->skin, ", the domain says ", pm.skin);
    if (pm.skin >= 0) {
      const std::size_t joints = scene.skins[std::size_t(pm.skin)].joints.size();
      for (uint32_t w = p.wedge_begin; w < p.wedge_begin + p.wedge_count; ++w)
        for (int k = 0; k < 4 * pm.influence_sets; ++k)
          if (pm.weights[w][k] > 0.0f && pm.joints[w][k] >= joints)
            fail(pw, ": wedge ", w, " uses joint ", pm.joints[w][k], " of a skin with ", joints);
    }
    out.push_back(src);
  }
  return out;
}

// Format 3.x: the domains come from the stream section; the primitives hold the finest level's
// wedges only (in PM order), which must be what the stream's finest level draws.
std::vector<ProgressiveMesh> parse_streamable(const Value& ext, Scene& scene) {
  const std::string root = kExtensionName;
  const tinygltf::Model& model = scene.source->model;
  const Value& views = required(ext, "stream", root);
  if (!views.IsArray() || views.ArrayLen() != 2) fail(root, ".stream: not an array of two bufferViews");
  StreamReader reader(StreamReader::Input::kSection);
  for (int k = 0; k < 2; ++k) {
    const std::string field = root + ".stream[" + std::to_string(k) + "]";
    const auto [bytes, size] = view_bytes(model, as_int(views.Get(k), field), field);
    reader.feed(bytes, size);
  }
  reader.finish();
  auto domains = reader.domains_complete();
  if (!domains) fail(root, ".stream: ", domains.error().message);
  std::set<std::pair<int, int>> claimed;
  for (std::size_t d = 0; d < domains->size(); ++d) {
    const ProgressiveMesh& pm = (*domains)[d];
    const std::string where = root + ".stream.domains[" + std::to_string(d) + "]";
    if (pm.skin >= int(scene.skins.size())) fail(where, ": skin ", pm.skin, " out of range");
    const std::vector<Primitive*> sources = domain_sources(scene, pm, where, claimed);
    const LevelMesh finest = level_mesh(pm, pm.vsplit_count());
    for (std::size_t i = 0; i < sources.size(); ++i) {
      const PmPrimitive& p = pm.primitives[i];
      const Primitive& src = *sources[i];
      // The live wedges at the finest level, in PM order, are the primitive's vertices.
      std::vector<uint32_t> local(p.wedge_count, kNoParent);
      const uint32_t* level = finest.indices.data() + 3 * std::size_t(p.face_begin);
      const std::size_t corners = 3 * std::size_t(finest.active_faces[i]);
      for (std::size_t c = 0; c < corners; ++c) local[level[c] - p.wedge_begin] = 0;
      uint32_t live = 0;
      for (uint32_t& l : local)
        if (l == 0) l = live++;
      const std::string pw = where + ".primitives[" + std::to_string(i) + "]";
      if (src.positions.size() != live)
        fail(pw, ": the primitive has ", src.positions.size(), " vertices, the stream's finest level ", live);
      if (src.indices.size() != corners)
        fail(pw, ": the primitive has ", src.indices.size(), " indices, the stream's finest level ", corners);
      for (std::size_t c = 0; c < corners; ++c) {
        const uint32_t w = level[c] - p.wedge_begin;
        if (src.indices[c] != local[w] || src.positions[local[w]] != pm.positions[level[c]])
          fail(pw, ": corner ", c, " differs between the primitive and the stream's finest level");
      }
      if (src.normals.empty() != pm.normals.empty() || src.uvs.empty() != pm.uvs.empty() ||
          src.influence_sets != pm.influence_sets)
        fail(pw, ": normals, TEXCOORD_0 or joint sets differ between the primitive and the stream");
    }
    for (std::size_t i = 0; i < sources.size(); ++i) fill_primitive(*sources[i], pm, i, finest);
  }
  return std::move(*domains);
}

Expected<Container> parse_container(Scene scene, const std::string& name) {
  const std::string root = kExtensionName;
  try {
    if (!scene.source) fail("no source document");
    const tinygltf::Model& model = scene.source->model;
    auto it = model.extensions.find(kExtensionName);
    if (it == model.extensions.end()) fail("no ", root, " extension: not a skelpm container");
    const Value& ext = it->second;
    if (!ext.IsObject()) fail(root, ": not an object");

    const Value& version = required(ext, "version", root);
    if (!version.IsString()) fail(root, ".version: not a string");
    const std::string text = version.Get<std::string>();
    // Digits, one dot, digits: nothing else (no sign, no space), each part at most 9 digits.
    const std::size_t dot = text.find('.');
    const auto digits = [](const std::string& part) {
      return !part.empty() && part.size() <= 9 && part.find_first_not_of("0123456789") == std::string::npos;
    };
    if (dot == std::string::npos || !digits(text.substr(0, dot)) || !digits(text.substr(dot + 1)))
      fail(root, ".version: '", text, "' is not MAJOR.MINOR");
    const int major = std::stoi(text.substr(0, dot));
    if (major < kOldestFormatMajor || major > kFormatMajor)
      fail("unsupported ", root, " version ", text, " (this reader supports ", kOldestFormatMajor, ".x to ",
           kFormatMajor, ".x)");

    Container out;
    if (major == 3) {
      out.domains = parse_streamable(ext, scene);
      const Value::Array& poses = optional_array(ext, "poses", root);
      for (std::size_t i = 0; i < poses.size(); ++i)
        out.training_poses.push_back(parse_pose(poses[i], root + ".poses[" + std::to_string(i) + "]", scene));
      out.scene = std::move(scene);
      return out;
    }
    const Value::Array& poses = optional_array(ext, "poses", root);
    for (std::size_t i = 0; i < poses.size(); ++i)
      out.training_poses.push_back(parse_pose(poses[i], root + ".poses[" + std::to_string(i) + "]", scene));

    Reader reader(model);
    std::set<std::pair<int, int>> claimed;
    std::map<std::pair<int, int>, const Primitive*> imported;  // (mesh, primitive) -> imported
    for (const Primitive& sp : scene.primitives) imported[{sp.mesh, sp.index}] = &sp;
    const Value::Array& domains = optional_array(ext, "domains", root);
    for (std::size_t d = 0; d < domains.size(); ++d)
      out.domains.push_back(parse_domain(domains[d], root + ".domains[" + std::to_string(d) + "]", scene, reader, claimed, imported));
    out.scene = std::move(scene);
    return out;
  } catch (const Failure& f) {
    return Error{name + ": " + f.what()};
  } catch (const std::exception& e) {
    return Error{name + ": " + e.what()};
  }
}

}  // namespace

Expected<Container> load_container(const std::string& path, const LoadOptions& options) {
  auto scene = load_scene(path, options);
  if (!scene) return scene.error();
  return parse_container(std::move(*scene), path);
}

Expected<Container> open_model(const std::string& path, const LoadOptions& options) {
  auto scene = load_scene(path, options);
  if (!scene) return scene.error();
  if (has_container_extension(*scene)) return parse_container(std::move(*scene), path);
  Container plain;
  plain.scene = std::move(*scene);
  return plain;
}

Expected<Container> load_container_from_memory(const void* data, std::size_t size, const std::string& name,
                                               const LoadOptions& options) {
  auto scene = load_scene_from_memory(data, size, name, options);
  if (!scene) return scene.error();
  return parse_container(std::move(*scene), name);
}

Expected<Container> importer::load_owned_container(std::vector<unsigned char> bytes, const std::string& name,
                                                  const LoadOptions& options) {
  auto scene = load_owned_scene(std::move(bytes), name, options);
  if (!scene) return scene.error();
  return parse_container(std::move(*scene), name);
}

Expected<Container> stream_container(const Scene& head, const StreamReader& reader) {
  try {
    if (!reader.drawable()) fail("no complete level has arrived yet");
    Container out;
    out.scene = head;
    std::set<std::pair<int, int>> claimed;
    for (std::size_t d = 0; d < reader.domains().size(); ++d) {
      ProgressiveMesh pm = reader.snapshot(d);
      const std::string where = std::string(kExtensionName) + ".stream.domains[" + std::to_string(d) + "]";
      if (pm.skin >= int(out.scene.skins.size())) fail(where, ": skin ", pm.skin, " out of range");
      const std::vector<Primitive*> sources = domain_sources(out.scene, pm, where, claimed);
      const LevelMesh finest = level_mesh(pm, pm.vsplit_count());
      for (std::size_t i = 0; i < sources.size(); ++i) fill_primitive(*sources[i], pm, i, finest);
      out.domains.push_back(std::move(pm));
    }
    if (head.source) {
      auto it = head.source->model.extensions.find(kExtensionName);
      if (it != head.source->model.extensions.end()) {
        const Value::Array& poses = optional_array(it->second, "poses", kExtensionName);
        for (std::size_t i = 0; i < poses.size(); ++i)
          out.training_poses.push_back(parse_pose(poses[i], std::string(kExtensionName) + ".poses[" + std::to_string(i) + "]", out.scene));
      }
    }
    return out;
  } catch (const Failure& f) {
    return Error{f.what()};
  } catch (const std::exception& e) {
    return Error{e.what()};
  }
}

bool has_container_extension(const Scene& scene) {
  return scene.source && scene.source->model.extensions.count(kExtensionName) > 0;
}

}  // namespace pm
