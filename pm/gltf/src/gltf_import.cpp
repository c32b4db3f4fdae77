// glTF 2.0 -> Scene. tinygltf checks the document's structure but not its ranges, so every index,
// offset, stride and count is checked here before it is used: the input is untrusted.
#include "pm/gltf_import.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <new>
#include <set>
#include <sstream>
#include <type_traits>

#include <glm/gtc/type_ptr.hpp>

#include "decode.h"
#include "document_gate.h"
#include "pm/file_access.h"
#include "pm/skeleton.h"
#include "source_document.h"

namespace pm {
namespace {

[[noreturn]] void fail(const std::string& message) { throw Failure(message); }

// Shortest readable form (3e+38, not 300000000000000000000000000000000000000.000000).
std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// A component type with its normalized flag: the unit of what an attribute may be stored as.
struct Format {
  int component;
  bool normalized;
};

constexpr Format kFloat{TINYGLTF_COMPONENT_TYPE_FLOAT, false};
constexpr Format kByteN{TINYGLTF_COMPONENT_TYPE_BYTE, true};
constexpr Format kUByteN{TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, true};
constexpr Format kShortN{TINYGLTF_COMPONENT_TYPE_SHORT, true};
constexpr Format kUShortN{TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, true};
constexpr Format kUByte{TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, false};
constexpr Format kUShort{TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, false};
constexpr Format kUInt{TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, false};
constexpr Format kByte{TINYGLTF_COMPONENT_TYPE_BYTE, false};
constexpr Format kShort{TINYGLTF_COMPONENT_TYPE_SHORT, false};

// Vertex attribute forms: the core ones plus those KHR_mesh_quantization adds (the dequantising
// scale then sits in the node transform, the inverse bind matrices or KHR_texture_transform).
constexpr std::initializer_list<Format> kPositionFormats = {kFloat, kByte, kByteN, kUByte, kUByteN,
                                                            kShort, kShortN, kUShort, kUShortN};
constexpr std::initializer_list<Format> kNormalFormats = {kFloat, kByteN, kShortN};
constexpr std::initializer_list<Format> kTexcoordFormats = kPositionFormats;

int component_size(int component) {
  switch (component) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

int type_components(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    case TINYGLTF_TYPE_MAT4: return 16;
    default: return 0;  // MAT2/MAT3 are never read here (and would need column padding)
  }
}

std::string type_name(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return "SCALAR";
    case TINYGLTF_TYPE_VEC2: return "VEC2";
    case TINYGLTF_TYPE_VEC3: return "VEC3";
    case TINYGLTF_TYPE_VEC4: return "VEC4";
    case TINYGLTF_TYPE_MAT2: return "MAT2";
    case TINYGLTF_TYPE_MAT3: return "MAT3";
    case TINYGLTF_TYPE_MAT4: return "MAT4";
    default: return "type " + std::to_string(type);
  }
}

std::string format_name(Format f) {
  std::string base;
  switch (f.component) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: base = "BYTE"; break;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: base = "UNSIGNED_BYTE"; break;
    case TINYGLTF_COMPONENT_TYPE_SHORT: base = "SHORT"; break;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: base = "UNSIGNED_SHORT"; break;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: base = "UNSIGNED_INT"; break;
    case TINYGLTF_COMPONENT_TYPE_FLOAT: base = "FLOAT"; break;
    default: base = "component type " + std::to_string(f.component);
  }
  return f.normalized ? "normalized " + base : base;
}

// Calls f with a value of the C++ type that stores `component` (FLOAT for any other: the
// formats are checked before), so that a loop over an accessor's values is compiled per type.
template <class F>
decltype(auto) with_component_type(int component, F&& f) {
  switch (component) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: return f(int8_t{});
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return f(uint8_t{});
    case TINYGLTF_COMPONENT_TYPE_SHORT: return f(int16_t{});
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return f(uint16_t{});
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return f(uint32_t{});
    default: return f(float{});
  }
}

// One component stored as C, as a double, with the glTF normalisation rules (signed:
// max(c / max, -1); UNSIGNED_INT and FLOAT are never normalised).
template <class C>
double load_as(const unsigned char* p, bool normalized) {
  C v;
  std::memcpy(&v, p, sizeof v);
  if constexpr (std::is_same_v<C, int8_t>) return normalized ? std::max(v / 127.0, -1.0) : v;
  else if constexpr (std::is_same_v<C, uint8_t>) return normalized ? v / 255.0 : v;
  else if constexpr (std::is_same_v<C, int16_t>) return normalized ? std::max(v / 32767.0, -1.0) : v;
  else if constexpr (std::is_same_v<C, uint16_t>) return normalized ? v / 65535.0 : v;
  else return v;
}

// a + b <= limit without overflow.
bool fits(uint64_t a, uint64_t b, uint64_t limit) { return a <= limit && b <= limit - a; }

// The GLB framing (header, JSON chunk, optional BIN chunk), checked before tinygltf sees it:
// tinygltf answers every framing fault with "Invalid glTF binary.", which names nothing.
void check_glb_framing(const unsigned char* data, std::size_t size) {
  auto u32 = [&](std::size_t at) {
    uint32_t v;
    std::memcpy(&v, data + at, 4);
    return v;
  };
  if (size < 12) fail("GLB header needs 12 bytes, the file has " + std::to_string(size));
  if (u32(4) == 1) fail("glTF 1.0 is not supported (GLB version 1; only glTF 2.0 is read)");
  if (u32(4) != 2) fail("GLB version " + std::to_string(u32(4)) + " (only version 2 is supported)");
  const uint64_t length = u32(8);
  if (length > size)
    fail("GLB header says " + std::to_string(length) + " bytes, the file has " + std::to_string(size) +
         " (truncated?)");
  if (length < 20) fail("GLB has no JSON chunk (length " + std::to_string(length) + ")");
  const uint64_t json_length = u32(12);
  if (u32(16) != 0x4E4F534Au) fail("GLB chunk 0 is not a JSON chunk");
  if (json_length > length - 20)
    fail("GLB JSON chunk length " + std::to_string(json_length) + " runs past the end of the file (" +
         std::to_string(length) + " bytes)");
  const uint64_t bin_at = 20 + ((json_length + 3) & ~uint64_t(3));
  if (bin_at + 8 <= length) {
    const uint64_t bin_length = u32(std::size_t(bin_at));
    if (bin_length > length - bin_at - 8)
      fail("GLB chunk 1 length " + std::to_string(bin_length) + " runs past the end of the file (" +
           std::to_string(length) + " bytes)");
  }
}

// A document that is neither GLB nor JSON gets that said, not a JSON parser's complaint.
void check_json_start(const unsigned char* data, std::size_t size) {
  std::size_t i = 0;
  if (size >= 3 && data[0] == 0xEF && data[1] == 0xBB && data[2] == 0xBF) i = 3;  // UTF-8 BOM
  while (i < size && (data[i] == ' ' || data[i] == '\t' || data[i] == '\n' || data[i] == '\r')) ++i;
  if (i == size || data[i] != '{') fail("not a glTF file: no GLB magic 'glTF' and no JSON object");
}

class Importer {
 public:
  Importer(const tinygltf::Model& model, uint64_t budget) : m_(model), budget_left_(budget) {}

  Scene run() {  // (extensionsRequired: checked by DocumentGate before tinygltf parsed the file)
    check_references();
    Scene scene;
    import_nodes(scene);
    check_rest_transforms(scene);
    import_roots(scene);
    import_skins(scene);
    import_primitives(scene);
    import_clips(scene);
    return scene;
  }

 private:
  void charge(uint64_t bytes, const std::string& what) {
    if (bytes > budget_left_)
      fail(what + " needs " + std::to_string(bytes) + " bytes, over the memory budget (" +
           std::to_string(budget_left_) + " bytes left)");
    budget_left_ -= bytes;
  }

  // Reads accessor `index` as `type` in one of `formats`, every element's components in a row,
  // applying sparse substitution; float data must be finite.
  template <class T>
  std::vector<T> read(int index, int type, std::initializer_list<Format> formats, const std::string& what) {
    if (index < 0 || size_t(index) >= m_.accessors.size())
      fail(what + ": accessor " + std::to_string(index) + " does not exist");
    const tinygltf::Accessor& a = m_.accessors[size_t(index)];
    const std::string label = "accessor " + std::to_string(index) + " (" + what + ")";
    if (a.type != type) fail(label + ": type is " + type_name(a.type) + ", expected " + type_name(type));
    const Format format{a.componentType, a.normalized};
    bool allowed = false;
    std::string expected;
    for (Format f : formats) {
      allowed |= f.component == format.component && f.normalized == format.normalized;
      expected += (expected.empty() ? "" : " or ") + format_name(f);
    }
    if (!allowed) fail(label + ": stored as " + format_name(format) + ", expected " + expected);

    const uint64_t components = uint64_t(type_components(type));
    const uint64_t csize = uint64_t(component_size(format.component));
    const uint64_t elem = components * csize;
    if (a.count > budget_left_ / (components * sizeof(T)))
      fail(label + ": count " + std::to_string(a.count) + " is over the memory budget");
    charge(a.count * components * sizeof(T), label);

    // The accessor must fit its bufferView before its array is allocated: a tiny file must not
    // make us zero gigabytes only to find that out.
    const unsigned char* base = nullptr;
    uint64_t stride = elem;
    if (a.bufferView >= 0 && a.count > 0) {
      base = view_bytes(a.bufferView, label);
      const tinygltf::BufferView& view = m_.bufferViews[size_t(a.bufferView)];
      stride = view.byteStride ? uint64_t(view.byteStride) : elem;
      if (stride < elem)
        fail(label + ": byteStride " + std::to_string(stride) + " is smaller than an element (" +
             std::to_string(elem) + " bytes)");
      const uint64_t span = (a.count - 1) * stride;  // count is budget-bounded: no overflow
      if (!fits(a.byteOffset, span, view.byteLength) || !fits(a.byteOffset + span, elem, view.byteLength))
        fail(label + ": byteOffset " + std::to_string(a.byteOffset) + " + " + std::to_string(a.count) +
             " elements of stride " + std::to_string(stride) + " run past bufferView " +
             std::to_string(a.bufferView) + " (" + std::to_string(view.byteLength) + " bytes)");
    } else if (a.bufferView < -1) {
      fail(label + ": bufferView " + std::to_string(a.bufferView) + " does not exist");
    }
    std::vector<T> out(size_t(a.count * components), T(0));
    with_component_type(format.component, [&](auto stored) {
      using C = decltype(stored);
      auto store = [&](size_t element, const unsigned char* p) {
        for (uint64_t c = 0; c < components; ++c) {
          const double v = load_as<C>(p + c * sizeof(C), format.normalized);
          if constexpr (std::is_floating_point_v<C>)
            if (!std::isfinite(v)) fail(label + ": non-finite value at element " + std::to_string(element));
          out[size_t(element * components + c)] = T(v);
        }
      };
      if (base)
        for (size_t i = 0; i < a.count; ++i) store(i, base + a.byteOffset + i * stride);
      // No bufferView: the base is zeros (glTF), usually replaced by sparse values.
      if (a.sparse.isSparse) read_sparse(a, elem, label, store);
    });
    return out;
  }

  // Sparse substitution: each listed element of accessor `a` (elements of `elem` bytes) goes
  // through `store(element, bytes)`.
  template <class Store>
  void read_sparse(const tinygltf::Accessor& a, uint64_t elem, const std::string& label, Store& store) const {
    const auto& s = a.sparse;
    if (s.count < 1 || uint64_t(s.count) > a.count)
      fail(label + ": sparse count " + std::to_string(s.count) + " is not in 1.." + std::to_string(a.count));
    const Format index_format{s.indices.componentType, false};
    if (index_format.component != kUByte.component && index_format.component != kUShort.component &&
        index_format.component != kUInt.component)
      fail(label + ": sparse indices stored as " + format_name(index_format) +
           ", expected UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT");
    const uint64_t isize = uint64_t(component_size(index_format.component));
    const unsigned char* indices =
        sparse_bytes(s.indices.bufferView, s.indices.byteOffset, uint64_t(s.count) * isize,
                     label + " sparse indices");
    const unsigned char* values =
        sparse_bytes(s.values.bufferView, s.values.byteOffset, uint64_t(s.count) * elem, label + " sparse values");
    with_component_type(index_format.component, [&](auto stored) {
      for (uint64_t k = 0; k < uint64_t(s.count); ++k) {
        const uint64_t target = uint64_t(load_as<decltype(stored)>(indices + k * isize, false));
        if (target >= a.count)
          fail(label + ": sparse index " + std::to_string(target) + " is past the accessor count " +
               std::to_string(a.count));
        store(size_t(target), values + k * elem);
      }
      return 0;
    });
  }

  // Start of bufferView `index`, checked to lie inside its buffer.
  const unsigned char* view_bytes(int index, const std::string& label) const {
    if (index < 0 || size_t(index) >= m_.bufferViews.size())
      fail(label + ": bufferView " + std::to_string(index) + " does not exist");
    const tinygltf::BufferView& view = m_.bufferViews[size_t(index)];
    if (view.buffer < 0 || size_t(view.buffer) >= m_.buffers.size())
      fail(label + ": bufferView " + std::to_string(index) + " names buffer " + std::to_string(view.buffer) +
           ", which does not exist");
    const tinygltf::Buffer& buffer = m_.buffers[size_t(view.buffer)];
    if (!fits(view.byteOffset, view.byteLength, buffer.data.size()))
      fail(label + ": bufferView " + std::to_string(index) + " (offset " + std::to_string(view.byteOffset) +
           ", length " + std::to_string(view.byteLength) + ") runs past buffer " + std::to_string(view.buffer) +
           " (" + std::to_string(buffer.data.size()) + " bytes)");
    return buffer.data.data() + view.byteOffset;
  }

  const unsigned char* sparse_bytes(int view_index, int offset, uint64_t bytes, const std::string& label) const {
    const unsigned char* base = view_bytes(view_index, label);
    const tinygltf::BufferView& view = m_.bufferViews[size_t(view_index)];
    if (offset < 0 || !fits(uint64_t(offset), bytes, view.byteLength))
      fail(label + ": byteOffset " + std::to_string(offset) + " + " + std::to_string(bytes) +
           " bytes run past bufferView " + std::to_string(view_index));
    return base + offset;
  }

  // Finite as double is not enough: the Scene holds floats (1e300 becomes inf).
  static void check_finite(const std::vector<double>& values, const std::string& what) {
    for (double v : values)
      if (!std::isfinite(v)) fail(what + " has a non-finite value");
      else if (!std::isfinite(float(v))) fail(what + " has a value too large for a float (" + num(v) + ")");
  }

  // Indices the container writer copies into its output: each must name an object that exists.
  void check_references() const {
    auto check = [](int index, std::size_t count, const std::string& what, const char* kind) {
      if (index < -1 || (index >= 0 && std::size_t(index) >= count))
        fail(what + ": " + kind + " " + std::to_string(index) + " does not exist");
    };
    for (size_t i = 0; i < m_.skins.size(); ++i)
      check(m_.skins[i].skeleton, m_.nodes.size(), "skin " + std::to_string(i) + " skeleton", "node");
    size_t lights = m_.lights.size();
    for (size_t i = 0; i < m_.nodes.size(); ++i) {
      const std::string label = "node " + std::to_string(i);
      check(m_.nodes[i].camera, m_.cameras.size(), label, "camera");
      const auto ext = m_.nodes[i].extensions.find("KHR_lights_punctual");
      if (ext != m_.nodes[i].extensions.end() && ext->second.Has("light")) {
        const tinygltf::Value& light = ext->second.Get("light");
        if (!light.IsInt()) fail(label + ": KHR_lights_punctual light is not an index");
        check(light.GetNumberAsInt(), lights, label + " KHR_lights_punctual", "light");
      }
    }
    for (size_t i = 0; i < m_.textures.size(); ++i) {
      check(m_.textures[i].source, m_.images.size(), "texture " + std::to_string(i), "image");
      check(m_.textures[i].sampler, m_.samplers.size(), "texture " + std::to_string(i), "sampler");
    }
    for (size_t i = 0; i < m_.materials.size(); ++i) {
      const tinygltf::Material& mat = m_.materials[i];
      const std::string label = "material " + std::to_string(i);
      for (const auto& [slot, index] : {std::pair{"baseColorTexture", mat.pbrMetallicRoughness.baseColorTexture.index},
                                        {"metallicRoughnessTexture", mat.pbrMetallicRoughness.metallicRoughnessTexture.index},
                                        {"normalTexture", mat.normalTexture.index},
                                        {"occlusionTexture", mat.occlusionTexture.index},
                                        {"emissiveTexture", mat.emissiveTexture.index}})
        check(index, m_.textures.size(), label + " " + slot, "texture");
    }
    for (size_t i = 0; i < m_.images.size(); ++i)
      if (m_.images[i].bufferView < -1 || m_.images[i].bufferView >= int(m_.bufferViews.size()))
        check(m_.images[i].bufferView, m_.bufferViews.size(), "image " + std::to_string(i), "bufferView");
  }

  // A chain of finite transforms can still overflow (scales of 1e30 on three levels).
  static void check_rest_transforms(const Scene& scene) {
    const std::vector<glm::mat4> globals = global_transforms(scene, rest_pose(scene));
    for (size_t i = 0; i < globals.size(); ++i)
      for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r)
          if (!std::isfinite(globals[i][c][r]))
            fail("node " + std::to_string(i) + ": its world transform in the rest pose is not finite (the chain of node transforms overflows a float)");
  }

  void import_nodes(Scene& scene) {
    const size_t n = m_.nodes.size();
    scene.nodes.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const tinygltf::Node& src = m_.nodes[i];
      Node& node = scene.nodes[i];
      const std::string label = "node " + std::to_string(i);
      node.name = src.name;
      if (src.mesh < -1 || src.mesh >= int(m_.meshes.size()))
        fail(label + ": mesh " + std::to_string(src.mesh) + " does not exist");
      if (src.skin < -1 || src.skin >= int(m_.skins.size()))
        fail(label + ": skin " + std::to_string(src.skin) + " does not exist");
      node.mesh = src.mesh;
      node.skin = src.skin;
      const std::vector<double>& weights = !src.weights.empty() || src.mesh < 0 ? src.weights : m_.meshes[size_t(src.mesh)].weights;
      check_finite(weights, label + " weights");
      node.weights.assign(weights.begin(), weights.end());
      if (!src.matrix.empty()) {
        if (src.matrix.size() != 16) fail(label + ": matrix has " + std::to_string(src.matrix.size()) + " values");
        check_finite(src.matrix, label + " matrix");
        node.has_matrix = true;
        float m[16];
        std::copy(src.matrix.begin(), src.matrix.end(), m);
        node.matrix = glm::make_mat4(m);  // both column-major
      }
      if (!src.translation.empty()) {
        if (src.translation.size() != 3) fail(label + ": translation needs 3 values");
        check_finite(src.translation, label + " translation");
        node.translation = glm::vec3(src.translation[0], src.translation[1], src.translation[2]);
      }
      if (!src.scale.empty()) {
        if (src.scale.size() != 3) fail(label + ": scale needs 3 values");
        check_finite(src.scale, label + " scale");
        node.scale = glm::vec3(src.scale[0], src.scale[1], src.scale[2]);
      }
      if (!src.rotation.empty()) {
        if (src.rotation.size() != 4) fail(label + ": rotation needs 4 values");
        check_finite(src.rotation, label + " rotation");
        const glm::quat q(float(src.rotation[3]), float(src.rotation[0]), float(src.rotation[1]),
                          float(src.rotation[2]));
        if (!(glm::length(q) > 1e-6f)) fail(label + ": rotation is not a unit quaternion");
        node.rotation = glm::normalize(q);  // exporters round to a few digits
      }
      for (int child : src.children) {
        if (child < 0 || size_t(child) >= n) fail(label + ": child " + std::to_string(child) + " does not exist");
        if (size_t(child) == i) fail(label + " is its own child");
        if (scene.nodes[size_t(child)].parent >= 0)
          fail("node " + std::to_string(child) + " has two parents (" +
               std::to_string(scene.nodes[size_t(child)].parent) + " and " + std::to_string(i) + ")");
        scene.nodes[size_t(child)].parent = int(i);
        node.children.push_back(child);
      }
    }
    // With one parent each, a node that no parentless node reaches lies on a cycle.
    std::vector<char> reached(n, 0);
    std::vector<int> stack;
    for (size_t i = 0; i < n; ++i)
      if (scene.nodes[i].parent < 0) stack.push_back(int(i));
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      reached[size_t(v)] = 1;
      for (int c : scene.nodes[size_t(v)].children) stack.push_back(c);
    }
    for (size_t i = 0; i < n; ++i)
      if (!reached[i]) fail("node " + std::to_string(i) + " is part of a cycle in the node hierarchy");
  }

  void import_roots(Scene& scene) const {
    if (m_.scenes.empty()) {
      for (size_t i = 0; i < scene.nodes.size(); ++i)
        if (scene.nodes[i].parent < 0) scene.roots.push_back(int(i));
      return;
    }
    if (m_.defaultScene < -1 || m_.defaultScene >= int(m_.scenes.size()))
      fail("default scene " + std::to_string(m_.defaultScene) + " does not exist");
    const int chosen = std::max(m_.defaultScene, 0);
    for (int root : m_.scenes[size_t(chosen)].nodes) {
      if (root < 0 || size_t(root) >= scene.nodes.size())
        fail("scene " + std::to_string(chosen) + ": node " + std::to_string(root) + " does not exist");
      if (scene.nodes[size_t(root)].parent >= 0)
        fail("scene " + std::to_string(chosen) + ": node " + std::to_string(root) + " is not a root");
      scene.roots.push_back(root);
    }
  }

  void import_skins(Scene& scene) {
    for (size_t s = 0; s < m_.skins.size(); ++s) {
      const tinygltf::Skin& src = m_.skins[s];
      const std::string label = "skin " + std::to_string(s);
      Skin skin;
      skin.name = src.name;
      if (src.joints.empty()) fail(label + " has no joints");
      if (src.joints.size() > 65536) fail(label + " has more joints than JOINTS_n can address");
      for (int j : src.joints) {
        if (j < 0 || size_t(j) >= scene.nodes.size())
          fail(label + ": joint node " + std::to_string(j) + " does not exist");
        skin.joints.push_back(j);
      }
      if (src.inverseBindMatrices >= 0) {
        std::vector<float> m = read<float>(src.inverseBindMatrices, TINYGLTF_TYPE_MAT4, {kFloat},
                                           label + " inverseBindMatrices");
        if (m.size() != 16 * skin.joints.size())
          fail(label + ": inverseBindMatrices has " + std::to_string(m.size() / 16) + " matrices for " +
               std::to_string(skin.joints.size()) + " joints");
        for (size_t j = 0; j < skin.joints.size(); ++j) skin.inverse_bind.push_back(glm::make_mat4(&m[16 * j]));
      } else {
        skin.inverse_bind.assign(skin.joints.size(), glm::mat4(1.0f));
      }
      scene.skins.push_back(std::move(skin));
    }
  }

  void import_primitives(Scene& scene) {
    // The first instancing node decides; a skinned instance wins over an unskinned one. One pass
    // over the nodes (not one per mesh: 20k meshes x 200k nodes must not take seconds).
    std::vector<int> first_node(m_.meshes.size(), -1), first_skinned(m_.meshes.size(), -1);
    std::vector<std::set<int>> mesh_skins(m_.meshes.size());
    std::vector<std::vector<int>> moved_skinned(m_.meshes.size());  // skinning nodes with a transform
    for (size_t i = 0; i < scene.nodes.size(); ++i) {
      const Node& n = scene.nodes[i];
      if (n.mesh < 0) continue;
      if (first_node[size_t(n.mesh)] < 0) first_node[size_t(n.mesh)] = int(i);
      if (n.skin >= 0) {
        if (first_skinned[size_t(n.mesh)] < 0) first_skinned[size_t(n.mesh)] = int(i);
        mesh_skins[size_t(n.mesh)].insert(n.skin);
        const bool moved = n.has_matrix ? n.matrix != glm::mat4(1.0f)
                                        : n.translation != glm::vec3(0.0f) || n.scale != glm::vec3(1.0f) ||
                                              n.rotation != glm::quat(1.0f, 0.0f, 0.0f, 0.0f);
        if (moved) moved_skinned[size_t(n.mesh)].push_back(int(i));
      }
    }
    for (size_t mesh = 0; mesh < m_.meshes.size(); ++mesh) {
      int node = first_node[mesh];
      const int skinned_node = first_skinned[mesh];
      const std::set<int>& skins = mesh_skins[mesh];
      if (node < 0) continue;  // not instanced: not part of what is drawn
      if (skinned_node >= 0) node = skinned_node;
      const int skin = skinned_node >= 0 ? scene.nodes[size_t(skinned_node)].skin : -1;
      for (int i : moved_skinned[mesh])
        scene.warnings.push_back("node " + std::to_string(i) + " skins mesh " + std::to_string(mesh) +
                                 " and has a transform of its own, which glTF ignores (its joints place it)");
      if (skins.size() > 1)
        scene.warnings.push_back("mesh " + std::to_string(mesh) + " is instanced with " +
                                 std::to_string(skins.size()) + " skins; using skin " + std::to_string(skin) +
                                 " of node " + std::to_string(node));
      const size_t first = scene.primitives.size();
      for (size_t p = 0; p < m_.meshes[mesh].primitives.size(); ++p)
        import_primitive(scene, int(mesh), int(p), node, skin);
      if (skin >= 0) fill_zero_weights(scene, first, int(mesh));
    }
  }

  // Vertices whose weights sum to 0 (the spec forbids it, exporters write it) take the weights of
  // the nearest weighted vertex of their mesh. A uniform grid over the weighted vertices keeps
  // the search near-linear.
  void fill_zero_weights(Scene& scene, size_t first, int mesh) {
    struct Ref {
      size_t prim;
      size_t vertex;
    };
    std::vector<Ref> weighted, zero;
    for (size_t p = first; p < scene.primitives.size(); ++p) {
      const Primitive& prim = scene.primitives[p];
      for (size_t v = 0; v < prim.weights.size(); ++v) {
        float sum = 0.0f;
        for (float w : prim.weights[v]) sum += w;
        (sum > 0.0f ? weighted : zero).push_back({p, v});
      }
    }
    if (zero.empty()) return;
    if (weighted.empty())
      fail("mesh " + std::to_string(mesh) + ": the weights of every vertex sum to 0 (no vertex is bound to a joint)");
    auto pos = [&](const Ref& r) { return glm::dvec3(scene.primitives[r.prim].positions[r.vertex]); };
    glm::dvec3 lo(std::numeric_limits<double>::max()), hi(std::numeric_limits<double>::lowest());
    for (const Ref& r : weighted) {
      lo = glm::min(lo, pos(r));
      hi = glm::max(hi, pos(r));
    }
    const double extent = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z, 1e-30});
    const int cells = std::max(1, std::min(256, int(std::cbrt(double(weighted.size())))));
    const double size = extent / cells;
    auto cell_of = [&](const glm::dvec3& p) {
      glm::ivec3 c;
      for (int k = 0; k < 3; ++k) {
        // Clamped in double: a far or non-finite position must not overflow the int conversion.
        const double f = (p[k] - lo[k]) / size;
        c[k] = f >= double(cells - 1) ? cells - 1 : f > 0.0 ? int(f) : 0;
      }
      return c;
    };
    auto key = [&](const glm::ivec3& c) { return (size_t(c.x) * size_t(cells) + size_t(c.y)) * size_t(cells) + size_t(c.z); };
    std::vector<std::vector<size_t>> grid(size_t(cells) * size_t(cells) * size_t(cells));
    for (size_t i = 0; i < weighted.size(); ++i) grid[key(cell_of(pos(weighted[i])))].push_back(i);
    for (const Ref& z : zero) {
      const glm::dvec3 p = pos(z);
      const glm::ivec3 c = cell_of(p);
      double best = std::numeric_limits<double>::max();
      size_t best_i = 0;
      // Rings of cells around c until the ring's nearest possible point is farther than the best.
      for (int ring = 0; ring < cells; ++ring) {
        if (best < std::numeric_limits<double>::max() && (ring - 1) * size > std::sqrt(best)) break;
        for (int x = c.x - ring; x <= c.x + ring; ++x)
          for (int y = c.y - ring; y <= c.y + ring; ++y)
            for (int zc = c.z - ring; zc <= c.z + ring; ++zc) {
              if (std::max({std::abs(x - c.x), std::abs(y - c.y), std::abs(zc - c.z)}) != ring) continue;
              if (x < 0 || y < 0 || zc < 0 || x >= cells || y >= cells || zc >= cells) continue;
              for (size_t i : grid[key({x, y, zc})]) {
                const glm::dvec3 d = pos(weighted[i]) - p;
                const double d2 = glm::dot(d, d);
                if (d2 < best || (d2 == best && i < best_i)) {
                  best = d2;
                  best_i = i;
                }
              }
            }
      }
      const Ref& from = weighted[best_i];
      scene.primitives[z.prim].joints[z.vertex] = scene.primitives[from.prim].joints[from.vertex];
      scene.primitives[z.prim].weights[z.vertex] = scene.primitives[from.prim].weights[from.vertex];
    }
    scene.warnings.push_back("mesh " + std::to_string(mesh) + ": " + std::to_string(zero.size()) +
                             " vertices with weights summing to 0 took the weights of their nearest weighted vertex");
  }

  void import_primitive(Scene& scene, int mesh, int index, int node, int skin) {
    const tinygltf::Primitive& src = m_.meshes[size_t(mesh)].primitives[size_t(index)];
    const std::string label = "mesh " + std::to_string(mesh) + " primitive " + std::to_string(index);
    const int mode = src.mode < 0 ? TINYGLTF_MODE_TRIANGLES : src.mode;
    if (mode >= TINYGLTF_MODE_POINTS && mode <= TINYGLTF_MODE_LINE_STRIP) {
      scene.warnings.push_back(label + ": " + (mode == TINYGLTF_MODE_POINTS ? "points" : "lines") + " skipped");
      return;
    }
    if (mode > TINYGLTF_MODE_TRIANGLE_FAN) fail(label + ": unknown mode " + std::to_string(mode));
    auto attribute = [&](const std::string& name) {
      auto it = src.attributes.find(name);
      return it == src.attributes.end() ? -1 : it->second;
    };
    if (attribute("POSITION") < 0) {
      scene.warnings.push_back(label + ": no POSITION, skipped");
      return;
    }
    if (src.material < -1 || src.material >= int(m_.materials.size()))
      fail(label + ": material " + std::to_string(src.material) + " does not exist");

    Primitive prim;
    prim.mesh = mesh;
    prim.index = index;
    prim.material = src.material;
    prim.skin = skin;
    prim.node = node;

    const std::vector<float> pos =
        read<float>(attribute("POSITION"), TINYGLTF_TYPE_VEC3, kPositionFormats, label + " POSITION");
    const size_t n = pos.size() / 3;
    // Beyond this, squared lengths and quadrics overflow floats: such a mesh has no usable shape.
    constexpr float kMaxCoordinate = 1e18f;
    for (size_t k = 0; k < pos.size(); ++k)
      if (std::abs(pos[k]) > kMaxCoordinate)
        fail("accessor " + std::to_string(attribute("POSITION")) + " (" + label + " POSITION): coordinate " +
             num(pos[k]) + " at element " + std::to_string(k / 3) + " is beyond +-1e18");
    auto read_vertex = [&](const std::string& name, int type, std::initializer_list<Format> formats) {
      const int accessor = attribute(name);
      std::vector<float> values = read<float>(accessor, type, formats, label + " " + name);
      if (values.size() != n * size_t(type_components(type)))
        fail("accessor " + std::to_string(accessor) + " (" + label + " " + name + "): count " +
             std::to_string(values.size() / size_t(type_components(type))) + " differs from POSITION count " +
             std::to_string(n));
      return values;
    };
    charge(n * (sizeof(glm::vec3) * 2 + sizeof(glm::vec2)), label + " vertices");
    prim.positions.resize(n);
    if (n != 0) std::memcpy(prim.positions.data(), pos.data(), n * sizeof(glm::vec3));
    if (attribute("NORMAL") >= 0) {
      const std::vector<float> v = read_vertex("NORMAL", TINYGLTF_TYPE_VEC3, kNormalFormats);
      prim.normals.resize(n);
      if (n != 0) std::memcpy(prim.normals.data(), v.data(), n * sizeof(glm::vec3));
    }
    if (attribute("TEXCOORD_0") >= 0) {
      const std::vector<float> v = read_vertex("TEXCOORD_0", TINYGLTF_TYPE_VEC2, kTexcoordFormats);
      prim.uvs.resize(n);
      if (n != 0) std::memcpy(prim.uvs.data(), v.data(), n * sizeof(glm::vec2));
    }

    std::set<std::string> carried = {"POSITION", "NORMAL", "TEXCOORD_0"};
    if (skin >= 0) {
      const size_t joint_count = scene.skins[size_t(skin)].joints.size();
      if (attribute("JOINTS_0") < 0 || attribute("WEIGHTS_0") < 0)
        fail(label + " is skinned by node " + std::to_string(node) + " but has no JOINTS_0/WEIGHTS_0");
      // Sets JOINTS_0 .. JOINTS_{n-1} in a row (each with its WEIGHTS_n); one past kMaxInfluenceSets
      // is listed as dropped.
      prim.influence_sets = 1;
      for (int set = 1; set < kMaxInfluenceSets; ++set) {
        const std::string jname = "JOINTS_" + std::to_string(set), wname = "WEIGHTS_" + std::to_string(set);
        if (attribute(jname) < 0 && attribute(wname) < 0) break;
        if (attribute(jname) < 0 || attribute(wname) < 0) fail(label + ": " + jname + " and " + wname + " must come together");
        prim.influence_sets = set + 1;
      }
      charge(n * (sizeof(JointSet) + sizeof(WeightSet)), label + " skin data");
      prim.joints.assign(n, JointSet{});
      prim.weights.assign(n, WeightSet{});
      for (int set = 0; set < prim.influence_sets; ++set) {
        const std::string jname = "JOINTS_" + std::to_string(set), wname = "WEIGHTS_" + std::to_string(set);
        carried.insert(jname);
        carried.insert(wname);
        const std::vector<float> j = read_vertex(jname, TINYGLTF_TYPE_VEC4, {kUByte, kUShort});
        const std::vector<float> w = read_vertex(wname, TINYGLTF_TYPE_VEC4, {kFloat, kUByteN, kUShortN});
        for (size_t v = 0; v < n; ++v)
          for (int k = 0; k < 4; ++k) {
            if (j[4 * v + k] >= float(joint_count))
              fail(label + " " + jname + " vertex " + std::to_string(v) + ": joint " +
                   std::to_string(int(j[4 * v + k])) + " is past skin " + std::to_string(skin) + "'s " +
                   std::to_string(joint_count) + " joints");
            prim.joints[v][size_t(4 * set + k)] = uint16_t(j[4 * v + k]);
            prim.weights[v][size_t(4 * set + k)] = w[4 * v + k];
          }
      }
      // (A zero sum is filled in by fill_zero_weights once the whole mesh is read.)
      for (size_t v = 0; v < n; ++v)
        for (float w : prim.weights[v])
          if (w < 0.0f) fail(label + " vertex " + std::to_string(v) + ": negative weight " + std::to_string(w));
    }
    import_attributes(prim, src, label, carried);
    for (const auto& [name, accessor] : src.attributes)
      if (!carried.count(name)) prim.dropped.push_back(name);

    std::vector<uint32_t> corners;
    if (src.indices >= 0) {
      corners = read<uint32_t>(src.indices, TINYGLTF_TYPE_SCALAR, {kUByte, kUShort, kUInt}, label + " indices");
      for (size_t k = 0; k < corners.size(); ++k)
        if (corners[k] >= n)
          fail("accessor " + std::to_string(src.indices) + " (" + label + " indices): index " +
               std::to_string(corners[k]) + " at " + std::to_string(k) + " is past the vertex count " +
               std::to_string(n));
    } else {
      charge(n * sizeof(uint32_t), label + " indices");
      corners.resize(n);
      for (size_t k = 0; k < n; ++k) corners[k] = uint32_t(k);
    }
    prim.indices = triangulate(corners, mode, label);
    scene.primitives.push_back(std::move(prim));
  }

  // TANGENT, COLOR_n, TEXCOORD_n (n >= 1), _NAME and every morph target's deltas: read as floats
  // (normalised integers as their values), each recorded with how it was stored.
  void import_attributes(Primitive& prim, const tinygltf::Primitive& src, const std::string& label,
                         std::set<std::string>& carried) {
    const std::size_t n = prim.positions.size();
    const std::initializer_list<Format> unit = {kFloat, kByteN, kUByteN, kShortN, kUShortN};
    auto add = [&](const std::string& name, int target, int accessor, AttributeKind kind) {
      const std::string what = label + (target >= 0 ? " target " + std::to_string(target) + " " : " ") + name;
      if (accessor < 0 || size_t(accessor) >= m_.accessors.size())
        fail(what + ": accessor " + std::to_string(accessor) + " does not exist");
      const tinygltf::Accessor& a = m_.accessors[size_t(accessor)];
      int type = a.type;
      std::vector<float> values;
      if (kind == AttributeKind::kTangent) {
        type = TINYGLTF_TYPE_VEC4;
        values = read<float>(accessor, type, {kFloat, kByteN, kShortN}, what);
      } else if (kind == AttributeKind::kColor) {
        if (type != TINYGLTF_TYPE_VEC4) type = TINYGLTF_TYPE_VEC3;
        values = read<float>(accessor, type, {kFloat, kUByteN, kUShortN}, what);
      } else if (kind == AttributeKind::kTexcoord) {
        type = TINYGLTF_TYPE_VEC2;
        values = read<float>(accessor, type, unit, what);
      } else {
        if (type_components(type) < 1 || type_components(type) > 4)
          fail("accessor " + std::to_string(accessor) + " (" + what + "): type " + type_name(type) +
               " is not SCALAR or VEC2..VEC4");
        values = read<float>(accessor, type,
                             {kFloat, kByteN, kUByteN, kShortN, kUShortN, kUByte, kUShort, kUInt,
                              Format{TINYGLTF_COMPONENT_TYPE_BYTE, false}, Format{TINYGLTF_COMPONENT_TYPE_SHORT, false}},
                             what);
      }
      const int components = type_components(type);
      if (values.size() != n * size_t(components))
        fail("accessor " + std::to_string(accessor) + " (" + what + "): count " +
             std::to_string(values.size() / size_t(components)) + " differs from POSITION count " + std::to_string(n));
      VertexAttribute out;
      out.name = name;
      out.target = target;
      out.kind = kind;
      out.components = components;
      out.component_type = a.componentType;
      out.normalized = a.normalized;
      out.values = std::move(values);
      prim.attributes.push_back(std::move(out));
    };
    auto numbered = [](const std::string& name, const char* prefix) {
      const std::size_t len = std::strlen(prefix);
      return name.size() > len && name.compare(0, len, prefix) == 0 &&
             std::all_of(name.begin() + long(len), name.end(), [](char c) { return c >= '0' && c <= '9'; });
    };
    for (const auto& [name, accessor] : src.attributes) {
      if (carried.count(name)) continue;
      if (name == "TANGENT")
        add(name, -1, accessor, AttributeKind::kTangent);
      else if (numbered(name, "COLOR_"))
        add(name, -1, accessor, AttributeKind::kColor);
      else if (numbered(name, "TEXCOORD_"))
        add(name, -1, accessor, AttributeKind::kTexcoord);
      else if (name.rfind("_", 0) == 0)
        add(name, -1, accessor, AttributeKind::kOther);
      else
        continue;  // JOINTS_n / WEIGHTS_n past the carried sets, unknown names: listed as dropped
      carried.insert(name);
    }
    for (size_t t = 0; t < src.targets.size(); ++t)
      for (const auto& [name, accessor] : src.targets[t]) add(name, int(t), accessor, AttributeKind::kMorph);
  }

  std::vector<uint32_t> triangulate(std::vector<uint32_t>& corners, int mode, const std::string& label) {
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      if (corners.size() % 3 != 0)
        fail(label + ": " + std::to_string(corners.size()) + " indices is not a whole number of triangles");
      return std::move(corners);
    }
    std::vector<uint32_t> out;
    if (corners.size() < 3) return out;
    charge(3 * (corners.size() - 2) * sizeof(uint32_t), label + " triangulation");
    out.reserve(3 * (corners.size() - 2));
    for (size_t i = 0; i + 2 < corners.size(); ++i) {
      uint32_t a, b, c;
      if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {  // glTF: {v_i, v_i+(1+i%2), v_i+(2-i%2)}
        a = corners[i];
        b = corners[i + 1 + i % 2];
        c = corners[i + 2 - i % 2];
      } else {
        a = corners[i + 1];
        b = corners[i + 2];
        c = corners[0];
      }
      // Repeated indices in strips and fans are restarts, not geometry.
      if (a == b || b == c || a == c) continue;
      out.insert(out.end(), {a, b, c});
    }
    return out;
  }

  void import_clips(Scene& scene) {
    for (size_t a = 0; a < m_.animations.size(); ++a) {
      const tinygltf::Animation& src = m_.animations[a];
      const std::string label = "animation " + std::to_string(a);
      Clip clip;
      clip.name = src.name;
      int morph_channels = 0;
      bool any = false;
      for (size_t c = 0; c < src.channels.size(); ++c) {
        const tinygltf::AnimationChannel& ch = src.channels[c];
        const std::string clabel = label + " channel " + std::to_string(c);
        if (ch.sampler < 0 || size_t(ch.sampler) >= src.samplers.size())
          fail(clabel + ": sampler " + std::to_string(ch.sampler) + " does not exist");
        if (ch.target_node == -1) continue;  // glTF: a channel without a node is ignored
        if (ch.target_node < 0 || size_t(ch.target_node) >= scene.nodes.size())
          fail(clabel + ": target node " + std::to_string(ch.target_node) + " does not exist");
        Channel out;
        out.node = ch.target_node;
        int type = TINYGLTF_TYPE_VEC3;
        if (ch.target_path == "translation") {
          out.path = AnimPath::kTranslation;
        } else if (ch.target_path == "rotation") {
          out.path = AnimPath::kRotation;
          type = TINYGLTF_TYPE_VEC4;
        } else if (ch.target_path == "scale") {
          out.path = AnimPath::kScale;
        } else if (ch.target_path == "weights") {
          const tinygltf::Node& node = m_.nodes[size_t(ch.target_node)];
          const size_t targets = node.mesh >= 0 && size_t(node.mesh) < m_.meshes.size() &&
                                         !m_.meshes[size_t(node.mesh)].primitives.empty()
                                     ? m_.meshes[size_t(node.mesh)].primitives[0].targets.size()
                                     : 0;
          if (targets == 0) {
            ++morph_channels;  // nothing to weigh: ignored
            continue;
          }
          type = int(targets);  // components per key, see below
        } else {
          scene.warnings.push_back(clabel + ": target path '" + ch.target_path + "' dropped");
          continue;
        }
        const bool weights = ch.target_path == "weights";
        if (!weights && scene.nodes[size_t(ch.target_node)].has_matrix) {
          scene.warnings.push_back(clabel + " animates node " + std::to_string(ch.target_node) +
                                   ", which has a matrix (glTF forbids it): dropped");
          continue;
        }
        const tinygltf::AnimationSampler& sampler = src.samplers[size_t(ch.sampler)];
        const std::string slabel = label + " sampler " + std::to_string(ch.sampler);
        if (sampler.interpolation == "LINEAR" || sampler.interpolation.empty()) {
          out.interpolation = Interpolation::kLinear;
        } else if (sampler.interpolation == "STEP") {
          out.interpolation = Interpolation::kStep;
        } else if (sampler.interpolation == "CUBICSPLINE") {
          out.interpolation = Interpolation::kCubicSpline;
        } else {
          fail(slabel + ": unknown interpolation '" + sampler.interpolation + "'");
        }
        out.times = read<float>(sampler.input, TINYGLTF_TYPE_SCALAR, {kFloat}, slabel + " input");
        if (out.times.empty()) fail(slabel + ": input has no keys");
        for (size_t k = 1; k < out.times.size(); ++k)
          if (out.times[k] < out.times[k - 1])
            fail(slabel + ": key times decrease at key " + std::to_string(k));
        if (weights) {
          const size_t targets = size_t(type);
          type = TINYGLTF_TYPE_SCALAR;
          out.values = read<float>(sampler.output, type, {kFloat, kByteN, kUByteN, kShortN, kUShortN}, slabel + " output");
          const size_t per_key = targets * (out.interpolation == Interpolation::kCubicSpline ? 3 : 1);
          if (out.values.size() != out.times.size() * per_key)
            fail(slabel + ": output has " + std::to_string(out.values.size()) + " weights for " +
                 std::to_string(out.times.size()) + " keys of " + std::to_string(targets) + " targets");
          clip.start = any ? std::min(clip.start, out.times.front()) : out.times.front();
          clip.end = any ? std::max(clip.end, out.times.back()) : out.times.back();
          any = true;
          clip.weight_channels.push_back(std::move(out));
          continue;
        }
        if (out.path == AnimPath::kRotation)
          out.values =
              read<float>(sampler.output, type, {kFloat, kByteN, kUByteN, kShortN, kUShortN}, slabel + " output");
        else
          out.values = read<float>(sampler.output, type, {kFloat}, slabel + " output");
        const bool cubic = out.interpolation == Interpolation::kCubicSpline;
        const size_t per_key = size_t(type_components(type)) * (cubic ? 3 : 1);
        if (out.values.size() != out.times.size() * per_key)
          fail(slabel + ": output has " + std::to_string(out.values.size() / size_t(type_components(type))) +
               " values for " + std::to_string(out.times.size()) + " keys");
        clip.start = any ? std::min(clip.start, out.times.front()) : out.times.front();
        clip.end = any ? std::max(clip.end, out.times.back()) : out.times.back();
        any = true;
        clip.channels.push_back(std::move(out));
      }
      if (any && !std::isfinite(clip.end - clip.start))
        fail(label + ": key times span " + num(clip.start) + " to " + num(clip.end) +
             " s, which overflows a float");
      if (morph_channels > 0)
        scene.warnings.push_back(label + ": " + std::to_string(morph_channels) +
                                 " weight channel(s) animate nodes without morph targets: ignored");
      scene.clips.push_back(std::move(clip));
    }
  }

  const tinygltf::Model& m_;
  uint64_t budget_left_;
};

// Keeps external and data-URI images as their encoded bytes: the simplifier never needs pixels,
// and decoding untrusted images is risk without benefit. Images in a bufferView are left in the
// buffer untouched (tinygltf hands us a pointer it has not range-checked).
bool keep_image_bytes(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                      const unsigned char* bytes, int size, void*) {
  if (image->bufferView >= 0) return true;
  image->image.assign(bytes, bytes + std::max(size, 0));
  image->as_is = true;
  return true;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(line);
  return out;
}

Expected<Scene> load(const unsigned char* data, std::size_t size, const std::string& name,
                     const std::string& base_dir, const LoadOptions& options) {
  try {
    if (size == 0) fail("empty file");
    if (size > options.memory_budget) fail("file size " + std::to_string(size) + " is over the memory budget");
    if (size > std::numeric_limits<uint32_t>::max()) fail("files of 4 GiB or more are not supported");
    auto doc = std::make_shared<SourceDocument>();
    doc->path = name;
    doc->base_dir = base_dir;  // "" for input from memory: no external file
    const bool binary = size >= 4 && std::memcmp(data, "glTF", 4) == 0;
    if (binary)
      check_glb_framing(data, size);
    else
      check_json_start(data, size);
    uint32_t json_length = uint32_t(size);
    if (binary) std::memcpy(&json_length, data + 12, 4);
    DocumentGate gate(binary ? data + 20 : data, json_length, base_dir, options.memory_budget - size, !binary);
    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(&keep_image_bytes, nullptr);
    loader.SetFsCallbacks(gate.callbacks());
    std::string err, warn;
    const std::vector<unsigned char> prepared = prepare_compressed(data, size, binary);
    if (!prepared.empty()) {
      data = prepared.data();
      size = prepared.size();
    }
    const bool ok = binary ? loader.LoadBinaryFromMemory(&doc->model, &err, &warn, data, unsigned(size), base_dir)
                           : loader.LoadASCIIFromString(&doc->model, &err, &warn, reinterpret_cast<const char*>(data),
                                                        unsigned(size), base_dir);
    if (!ok) {
      if (!gate.read_error().empty()) fail(gate.read_error());
      std::string message;
      for (const std::string& line : lines(err)) message += (message.empty() ? "" : "; ") + line;
      fail(message.empty() ? "not a readable glTF document" : message);
    }
    if (doc->model.asset.version.rfind("1", 0) == 0) fail("glTF 1.0 is not supported (only glTF 2.0 is read)");
    // The document is held whole (the container writer copies it): charge its buffers.
    uint64_t held = size;
    for (const tinygltf::Buffer& b : doc->model.buffers) held += b.data.size();
    if (held > options.memory_budget) fail("buffers are over the memory budget");
    uint64_t budget_left = options.memory_budget - held;
    doc->decoded_views = decode_compressed(doc->model, budget_left);
    Scene scene = Importer(doc->model, budget_left).run();
    for (std::string& line : lines(warn)) scene.warnings.push_back(std::move(line));
    for (std::string& line : lines(err)) scene.warnings.push_back(std::move(line));
    scene.source = std::move(doc);
    return scene;
  } catch (const std::bad_alloc&) {
    return Error{name + ": out of memory"};
  } catch (const std::exception& e) {
    return Error{name + ": " + e.what()};
  }
}

}  // namespace

Expected<Scene> load_scene(const std::string& path, const LoadOptions& options) {
  auto bytes = read_input_file(path, options.memory_budget);
  if (!bytes) return bytes.error();
  const std::string dir = std::filesystem::path(path).parent_path().string();
  return load(bytes->data(), bytes->size(), path, dir.empty() ? "." : dir, options);
}

Expected<Scene> load_scene_from_memory(const void* data, std::size_t size, const std::string& name,
                                       const LoadOptions& options) {
  return load(static_cast<const unsigned char*>(data), size, name, "", options);
}

}  // namespace pm
