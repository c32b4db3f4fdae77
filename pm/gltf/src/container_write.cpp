// Writing the .glb/.gltf container (docs/format.md) and plain single-level glTFs.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <sys/stat.h>
#include <unistd.h>

#include <tiny_gltf.h>

#include "pm/container.h"
#include "pm/file_access.h"
#include "pm/split_order.h"
#include "source_document.h"

namespace pm {
namespace {

namespace fs = std::filesystem;
static_assert(std::endian::native == std::endian::little, "the container's binary arrays are written as in memory");

using Value = tinygltf::Value;
using Key = std::pair<int, int>;  // (glTF mesh, primitive)

template <class... Args>
[[noreturn]] void fail(const Args&... parts) {
  std::ostringstream s;
  (s << ... << parts);
  throw Failure(s.str());
}

// JSON has no inf or NaN (tinygltf would write null, which no reader takes back): every number
// written must be finite.
Value finite(double v, const char* what) {
  if (!std::isfinite(v)) fail(what, " ", v, " is not finite");
  return Value(v);
}

// One glTF primitive as written: its wedges (local ids) and triangles.
struct PrimitiveOut {
  std::vector<glm::vec3> positions, normals;
  std::vector<glm::vec2> uvs;
  int influence_sets = 0;
  std::vector<JointSet> joints;
  std::vector<WeightSet> weights;
  std::vector<uint32_t> indices;
  std::vector<VertexAttribute> attributes;  // those the primitive has, vertex ones and morph deltas
};

// Primitive p of `pm` at the level `lm`: every wedge of the primitive (`compact` false, the
// container) or only the wedges its live faces use, renumbered in PM order (discrete levels).
PrimitiveOut primitive_out(const ProgressiveMesh& pm, std::size_t p, const LevelMesh& lm, bool compact) {
  const PmPrimitive& prim = pm.primitives[p];
  const uint32_t* tri = lm.indices.data() + 3 * std::size_t(prim.face_begin);
  const std::size_t corners = 3 * std::size_t(lm.active_faces[p]);
  std::vector<uint32_t> local(prim.wedge_count, kNoParent);
  std::vector<uint32_t> wedges;  // global ids, in output order
  if (compact) {
    for (std::size_t c = 0; c < corners; ++c) local[tri[c] - prim.wedge_begin] = 0;
    for (uint32_t w = 0; w < prim.wedge_count; ++w)
      if (local[w] == 0) {
        local[w] = uint32_t(wedges.size());
        wedges.push_back(prim.wedge_begin + w);
      }
  } else {
    for (uint32_t w = 0; w < prim.wedge_count; ++w) {
      local[w] = w;
      wedges.push_back(prim.wedge_begin + w);
    }
  }
  PrimitiveOut out;
  out.influence_sets = pm.influence_sets;
  auto gather = [&](const auto& from, auto& to) {
    if (from.empty()) return;
    to.resize(wedges.size());
    for (std::size_t i = 0; i < wedges.size(); ++i) to[i] = from[wedges[i]];
  };
  gather(pm.positions, out.positions);
  gather(pm.normals, out.normals);
  gather(pm.uvs, out.uvs);
  if (pm.influence_sets > 0) {
    gather(pm.joints, out.joints);
    gather(pm.weights, out.weights);
  }
  for (std::size_t a = 0; a < pm.attributes.size(); ++a) {
    if (a < prim.has_attribute.size() && !prim.has_attribute[a]) continue;
    const VertexAttribute& from = pm.attributes[a];
    VertexAttribute attr;  // from's description, this primitive's wedges' values
    attr.name = from.name;
    attr.target = from.target;
    attr.kind = from.kind;
    attr.components = from.components;
    attr.component_type = from.component_type;
    attr.normalized = from.normalized;
    const std::size_t c = std::size_t(attr.components);
    attr.values.resize(wedges.size() * c);
    for (std::size_t i = 0; i < wedges.size(); ++i)
      std::copy_n(from.values.begin() + wedges[i] * c, c, attr.values.begin() + i * c);
    out.attributes.push_back(std::move(attr));
  }
  out.indices.resize(corners);
  for (std::size_t c = 0; c < corners; ++c) out.indices[c] = local[tri[c] - prim.wedge_begin];
  return out;
}

// The glTF-Validator wants unit normals, weights summing to 1 within float precision, no joint
// listed twice with a weight and joint 0 in unused slots.
glm::vec3 unit_normal(glm::vec3 n) {
  double x = n.x, y = n.y, z = n.z, len = std::sqrt(x * x + y * y + z * z);
  if (!std::isfinite(len) || len < 1e-20) return {0.0f, 0.0f, 1.0f};
  return {float(x / len), float(y / len), float(z / len)};
}

void normalise_influences(JointSet& joints, WeightSet& weights, int sets) {
  const int used = 4 * sets;
  for (int k = 0; k < used; ++k)
    for (int l = 0; l < k; ++l)
      if (weights[k] > 0.0f && weights[l] > 0.0f && joints[l] == joints[k]) {
        weights[l] += weights[k];
        weights[k] = 0.0f;
      }
  double sum = 0.0;
  for (int k = 0; k < used; ++k) sum += std::max(0.0f, weights[k]);
  if (!(sum > 0.0) || !std::isfinite(sum)) {
    weights.fill(0.0f);
    weights[0] = 1.0f;
  } else {
    for (int k = 0; k < used; ++k) weights[k] = float(std::max(0.0f, weights[k]) / sum);
    int largest = 0;
    for (int k = 1; k < used; ++k)
      if (weights[k] > weights[largest]) largest = k;
    double others = 0.0;
    for (int k = 0; k < used; ++k)
      if (k != largest) others += weights[k];
    weights[largest] = float(1.0 - others);
  }
  for (int k = 0; k < kMaxInfluences; ++k)
    if (k >= used || weights[k] == 0.0f) {
      weights[k] = 0.0f;
      joints[k] = 0;
    }
}

// Custom image writer that keeps every image's uri as it is (the default one re-encodes decoded
// pixels and breaks on images it did not decode).
bool keep_image_uri(const std::string*, const std::string*, const tinygltf::Image*, bool, std::string*, void*) {
  return false;
}

bool ends_with_glb(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext == ".glb";
}

class DocumentWriter {
 public:
  enum class Mode { kContainer, kSingleLevel };

  DocumentWriter(const Scene& scene, const BuildResult& result, Mode mode, const std::vector<std::size_t>& levels,
                 const WriteOptions& options, const std::string& output_path)
      : scene_(scene), result_(result), mode_(mode), levels_(levels), options_(options), output_path_(output_path) {}

  tinygltf::Model build() {
    check_inputs();
    m_ = scene_.source->model;
    erase_extension(kExtensionName);
    plan_primitives();
    strip_rewritten();
    add_lod_meshes();
    retire_replaced_accessors();
    rebuild_buffer();
    place_images();
    write_primitives();
    if (mode_ == Mode::kContainer) write_extension();
    add_lod_nodes();
    drop_unused_primitive_extensions();
    drop_unused_quantization();
    while (bin_.size() % 4) bin_.push_back(0);
    m_.buffers.clear();
    if (!bin_.empty()) {  // no data at all (a file passed through whole): no buffer, no empty BIN chunk
      tinygltf::Buffer buffer;
      buffer.data = std::move(bin_);
      m_.buffers = {std::move(buffer)};
    }
    return std::move(m_);
  }

 private:
  void check_inputs() {
    if (!scene_.source) fail("scene has no source document (load it with load_scene)");
    const tinygltf::Model& src = scene_.source->model;
    if (mode_ == Mode::kSingleLevel && levels_.size() != result_.domains.size())
      fail("levels: ", levels_.size(), " levels for ", result_.domains.size(), " domains");
    std::set<Key> seen;
    for (std::size_t d = 0; d < result_.domains.size(); ++d) {
      const ProgressiveMesh& pm = result_.domains[d];
      auto valid = validate(pm);
      if (!valid) fail("domains[", d, "]: ", valid.error().message);
      if (mode_ == Mode::kSingleLevel && levels_[d] > pm.vsplit_count())
        fail("levels[", d, "]: ", levels_[d], " > vsplit count ", pm.vsplit_count());
      for (std::size_t p = 0; p < pm.primitives.size(); ++p) {
        const PmPrimitive& prim = pm.primitives[p];
        if (prim.mesh < 0 || std::size_t(prim.mesh) >= src.meshes.size() || prim.primitive < 0 ||
            std::size_t(prim.primitive) >= src.meshes[prim.mesh].primitives.size())
          fail("domains[", d, "].primitives[", p, "]: mesh ", prim.mesh, " primitive ", prim.primitive,
               " not in the source document");
        if (!seen.insert({prim.mesh, prim.primitive}).second)
          fail("domains[", d, "].primitives[", p, "]: mesh ", prim.mesh, " primitive ", prim.primitive,
               " belongs to two domains");
        if (prim.face_count == 0) fail("domains[", d, "].primitives[", p, "]: no faces");
      }
    }
    for (float f : options_.lods)
      if (!(f > 0.0f && f <= 1.0f)) fail("lods: fraction ", f, " not in (0, 1]");
  }

  void erase_extension(const std::string& name) {
    m_.extensions.erase(name);
    for (auto* list : {&m_.extensionsUsed, &m_.extensionsRequired})
      list->erase(std::remove(list->begin(), list->end(), name), list->end());
  }

  void use_extension(const std::string& name) {
    if (std::find(m_.extensionsUsed.begin(), m_.extensionsUsed.end(), name) == m_.extensionsUsed.end())
      m_.extensionsUsed.push_back(name);
  }

  void plan_primitives() {
    fractions_ = options_.lods;
    std::sort(fractions_.begin(), fractions_.end(), std::greater<float>());
    lod_out_.resize(fractions_.size());
    // One budget over the whole model: each fraction is a model level of the merged split order.
    const SplitOrder order(result_.domains);
    std::vector<std::size_t> lod_levels;
    for (float f : fractions_) lod_levels.push_back(order.level_with_fraction(f));
    for (std::size_t d = 0; d < result_.domains.size(); ++d) {
      const ProgressiveMesh& pm = result_.domains[d];
      const bool container = mode_ == Mode::kContainer;
      LevelMesh lm = level_mesh(pm, container ? pm.vsplit_count() : levels_[d]);
      for (std::size_t p = 0; p < pm.primitives.size(); ++p) {
        Key key{pm.primitives[p].mesh, pm.primitives[p].primitive};
        out_[key] = primitive_out(pm, p, lm, !container);
        touched_meshes_.insert(key.first);
      }
      for (std::size_t k = 0; k < fractions_.size(); ++k) {
        LevelMesh lod = level_mesh(pm, order.domain_level(d, lod_levels[k]));
        for (std::size_t p = 0; p < pm.primitives.size(); ++p)
          lod_out_[k][{pm.primitives[p].mesh, pm.primitives[p].primitive}] = primitive_out(pm, p, lod, true);
      }
    }
  }

  // Clears the accessors of every rewritten primitive, its morph targets' too (the PM carries
  // them; the primitive keeps its target count), remembering them as candidates to drop. Mesh and
  // node weights and weight animations stay as they are.
  void strip_rewritten() {
    replaced_.assign(m_.accessors.size(), false);
    auto mark = [&](int a) {
      if (a >= 0 && std::size_t(a) < replaced_.size()) replaced_[a] = true;
    };
    for (int mi : touched_meshes_) {
      tinygltf::Mesh& mesh = m_.meshes[mi];
      for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
        tinygltf::Primitive& prim = mesh.primitives[pi];
        if (!out_.count({mi, int(pi)})) continue;
        for (auto& target : prim.targets) {
          for (auto& [name, a] : target) mark(a);
          target.clear();
        }
        for (auto& [name, a] : prim.attributes) mark(a);
        mark(prim.indices);
        prim.attributes.clear();
        prim.indices = -1;
        prim.mode = TINYGLTF_MODE_TRIANGLES;
        // The new indices are neither Draco-compressed nor fans of the source's n-gons.
        prim.extensions.erase("KHR_draco_mesh_compression");
        prim.extensions.erase("FB_ngon_encoding");
      }
    }
    // An animation without channels goes (glTF needs one; tinygltf would write it as null), and
    // the pose records' clip indices follow.
    std::vector<tinygltf::Animation> kept;
    for (std::size_t a = 0; a < m_.animations.size(); ++a) {
      if (m_.animations[a].channels.empty()) {
        removed_animations_.push_back(int(a));
        continue;
      }
      kept.push_back(std::move(m_.animations[a]));
    }
    m_.animations = std::move(kept);
  }

  void add_lod_meshes() {
    for (std::size_t k = 0; k < fractions_.size(); ++k)
      for (int mi : touched_meshes_) {
        tinygltf::Mesh mesh = m_.meshes[mi];
        mesh.name = (mesh.name.empty() ? "mesh" + std::to_string(mi) : mesh.name) + "_LOD" + std::to_string(k + 1);
        lod_mesh_[{int(k), mi}] = int(m_.meshes.size());
        m_.meshes.push_back(std::move(mesh));
      }
  }

  // No kept object is ever renumbered (an index inside an extension or extras this writer does not
  // know must still name the same object); new accessors and views are appended. An accessor only
  // the rewritten primitives used stays in its slot as a stand-in without data (count 1, zeros).
  void retire_replaced_accessors() {
    const std::size_t n = m_.accessors.size();
    std::vector<bool> referenced(n, false);
    auto ref = [&](int a) {
      if (a >= 0 && std::size_t(a) < n) referenced[a] = true;
    };
    for (auto& mesh : m_.meshes)
      for (auto& prim : mesh.primitives) {
        for (auto& [name, a] : prim.attributes) ref(a);
        ref(prim.indices);
        for (auto& target : prim.targets)
          for (auto& [name, a] : target) ref(a);
      }
    for (auto& skin : m_.skins) ref(skin.inverseBindMatrices);
    for (auto& anim : m_.animations)
      for (auto& s : anim.samplers) {
        ref(s.input);
        ref(s.output);
      }
    for (std::size_t a = 0; a < n; ++a) {
      if (referenced[a] || !replaced_[a]) continue;
      tinygltf::Accessor& acc = m_.accessors[a];
      acc.bufferView = -1;
      acc.byteOffset = 0;
      acc.count = 1;
      acc.sparse = {};
      acc.minValues.clear();
      acc.maxValues.clear();
    }
  }

  // Copies every buffer view into one new buffer at its own index, keeping each view's offset
  // modulo 4 so accessor alignment inside it is unchanged. A view that only stand-ins and decoded
  // compressed streams used keeps its slot with 4 zero bytes.
  void rebuild_buffer() {
    const std::size_t n = m_.bufferViews.size();
    std::vector<char> live(n, 0), retired(n, 0);
    auto mark = [&](std::vector<char>& set, int v) {
      if (v >= 0 && std::size_t(v) < n) set[v] = 1;
    };
    for (auto& a : m_.accessors) {
      mark(live, a.bufferView);
      if (a.sparse.isSparse) {
        mark(live, a.sparse.indices.bufferView);
        mark(live, a.sparse.values.bufferView);
      }
    }
    for (auto& image : m_.images) mark(live, image.bufferView);
    for (const tinygltf::Accessor& a : scene_.source->model.accessors) {
      mark(retired, a.bufferView);
      if (a.sparse.isSparse) {
        mark(retired, a.sparse.indices.bufferView);
        mark(retired, a.sparse.values.bufferView);
      }
    }
    for (int v : scene_.source->decoded_views) mark(retired, v);
    for (std::size_t v = 0; v < n; ++v) {
      tinygltf::BufferView& view = m_.bufferViews[v];
      if (!live[v] && retired[v]) {  // nothing but what this writer replaced used it
        while (bin_.size() % 4) bin_.push_back(0);
        view.buffer = 0;
        view.byteOffset = bin_.size();
        view.byteLength = 4;
        view.byteStride = 0;
        view.target = 0;
        bin_.insert(bin_.end(), 4, 0);
        continue;
      }
      if (view.buffer < 0 || std::size_t(view.buffer) >= m_.buffers.size())
        fail("bufferViews[", v, "]: buffer ", view.buffer, " out of range");
      const auto& data = m_.buffers[view.buffer].data;
      if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset)
        fail("bufferViews[", v, "]: bytes [", view.byteOffset, ", ", view.byteOffset + view.byteLength,
             ") past the end of buffer ", view.buffer, " (", data.size(), " bytes)");
      while (bin_.size() % 4 != view.byteOffset % 4) bin_.push_back(0);
      std::size_t offset = bin_.size();
      bin_.insert(bin_.end(), data.begin() + view.byteOffset, data.begin() + view.byteOffset + view.byteLength);
      view.buffer = 0;
      view.byteOffset = offset;
    }
  }

  // Embedded images stay embedded (a data URI becomes a bufferView); an external one is embedded
  // into a .glb output, or its URI rewritten relative to a .gltf output's folder.
  void place_images() {
    const bool glb = ends_with_glb(output_path_);
    for (tinygltf::Image& image : m_.images) {
      if (image.bufferView >= 0) continue;
      const bool external = !image.uri.empty();
      if (external && image.uri.find(':') != std::string::npos) continue;  // an absolute URL stays
      std::string mime = image.mimeType.empty() ? sniff_mime(image.image) : image.mimeType;
      if ((!external || glb) && !image.image.empty() && !mime.empty()) {
        image.bufferView = add_view(image.image.data(), image.image.size(), 0);
        image.mimeType = mime;
        image.uri.clear();
      } else if (external && !scene_.source->base_dir.empty()) {
        const fs::path target = fs::absolute(fs::path(scene_.source->base_dir) / decode_uri(image.uri));  // as the reader found it
        const fs::path folder = fs::absolute(fs::path(output_path_)).parent_path();
        image.uri = percent_encode(target.lexically_normal().lexically_relative(folder.lexically_normal()).generic_string());
      }
      image.image.clear();
    }
  }

  static std::string sniff_mime(const std::vector<unsigned char>& b) {
    if (b.size() >= 4 && b[0] == 0x89 && b[1] == 'P' && b[2] == 'N' && b[3] == 'G') return "image/png";
    if (b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return "image/jpeg";
    if (b.size() >= 12 && std::memcmp(b.data() + 8, "WEBP", 4) == 0) return "image/webp";
    if (b.size() >= 12 && std::memcmp(b.data() + 1, "KTX 20", 6) == 0) return "image/ktx2";
    return "";
  }

  static std::string percent_encode(const std::string& path) {
    std::string out;
    for (unsigned char c : path) {
      if (std::isalnum(c) || std::strchr("-._~/!$&'()*+,;=@", c)) {
        out.push_back(char(c));
      } else {
        char hex[4];
        std::snprintf(hex, sizeof hex, "%%%02X", c);
        out += hex;
      }
    }
    return out;
  }

  int add_view(const void* bytes, std::size_t size, int target) {
    while (bin_.size() % 4) bin_.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = bin_.size();
    view.byteLength = size;
    view.target = target;
    const auto* p = static_cast<const unsigned char*>(bytes);
    bin_.insert(bin_.end(), p, p + size);
    m_.bufferViews.push_back(std::move(view));
    return int(m_.bufferViews.size() - 1);
  }

  template <class T>
  int add_accessor(const std::vector<T>& items, int component, int type, int target) {
    tinygltf::Accessor a;
    a.bufferView = add_view(items.data(), items.size() * sizeof(T), target);
    a.componentType = component;
    a.type = type;
    // Flat arrays (4 joints per wedge) hold several values per element.
    a.count = items.size() * sizeof(T) /
              (tinygltf::GetComponentSizeInBytes(uint32_t(component)) * tinygltf::GetNumComponentsInType(uint32_t(type)));
    m_.accessors.push_back(std::move(a));
    return int(m_.accessors.size() - 1);
  }

  // Empty arrays have no buffer view (glTF forbids zero-length views): -1, see docs/format.md.
  template <class T>
  Value array_view(const std::vector<T>& items) {
    if (items.empty()) return Value(-1);
    return Value(add_view(items.data(), items.size() * sizeof(T), 0));
  }

  // A carried attribute as float, except an application-specific one stored as integers: written
  // back in its own component type (each element padded to 4 bytes, as vertex data must be).
  int add_attribute(const VertexAttribute& a) {
    static const int kTypes[] = {TINYGLTF_TYPE_SCALAR, TINYGLTF_TYPE_VEC2, TINYGLTF_TYPE_VEC3, TINYGLTF_TYPE_VEC4};
    const int type = kTypes[std::clamp(a.components, 1, 4) - 1];
    std::vector<float> values = a.values;
    if (a.kind == AttributeKind::kTangent && a.components == 4)
      for (std::size_t i = 0; i + 3 < values.size(); i += 4) {
        glm::vec3 t = unit_normal({values[i], values[i + 1], values[i + 2]});
        values[i] = t.x, values[i + 1] = t.y, values[i + 2] = t.z;
        values[i + 3] = values[i + 3] < 0.0f ? -1.0f : 1.0f;
      }
    int accessor;
    if (a.kind != AttributeKind::kOther || a.component_type == TINYGLTF_COMPONENT_TYPE_FLOAT) {
      accessor = add_accessor(values, TINYGLTF_COMPONENT_TYPE_FLOAT, type, TINYGLTF_TARGET_ARRAY_BUFFER);
    } else {
      const int csize = tinygltf::GetComponentSizeInBytes(uint32_t(a.component_type));
      const std::size_t elem = std::size_t(csize * a.components), stride = (elem + 3) / 4 * 4;
      const std::size_t count = values.size() / std::size_t(a.components);
      std::vector<unsigned char> bytes(count * stride, 0);
      for (std::size_t i = 0; i < values.size(); ++i)
        store_component(values[i], a.component_type, a.normalized,
                        &bytes[i / std::size_t(a.components) * stride + i % std::size_t(a.components) * std::size_t(csize)]);
      tinygltf::Accessor acc;
      acc.bufferView = add_view(bytes.data(), bytes.size(), TINYGLTF_TARGET_ARRAY_BUFFER);
      if (stride != elem) m_.bufferViews.back().byteStride = stride;
      acc.componentType = a.component_type;
      acc.normalized = a.normalized;
      acc.type = type;
      acc.count = count;
      m_.accessors.push_back(std::move(acc));
      accessor = int(m_.accessors.size() - 1);
    }
    if (a.target >= 0 && a.name == "POSITION") set_bounds(accessor, values);
    return accessor;
  }

  // The inverse of the importer's normalisation: round to the nearest stored value, clamped.
  static void store_component(float x, int component, bool normalized, unsigned char* out) {
    auto put = [&](auto lo, auto hi, double scale) {
      using T = decltype(lo);
      const T v = T(std::clamp(std::round(double(x) * scale), double(lo), double(hi)));
      std::memcpy(out, &v, sizeof(T));
    };
    switch (component) {
      case TINYGLTF_COMPONENT_TYPE_BYTE: put(int8_t(-127), int8_t(127), normalized ? 127.0 : 1.0); break;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: put(uint8_t(0), uint8_t(255), normalized ? 255.0 : 1.0); break;
      case TINYGLTF_COMPONENT_TYPE_SHORT: put(int16_t(-32767), int16_t(32767), normalized ? 32767.0 : 1.0); break;
      case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: put(uint16_t(0), uint16_t(65535), normalized ? 65535.0 : 1.0); break;
      default: put(uint32_t(0), uint32_t(0xffffffffu), 1.0); break;
    }
  }

  void set_bounds(int accessor, const std::vector<float>& xyz) {
    glm::vec3 lo(std::numeric_limits<float>::max()), hi(std::numeric_limits<float>::lowest());
    for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
      lo = glm::min(lo, glm::vec3(xyz[i], xyz[i + 1], xyz[i + 2]));
      hi = glm::max(hi, glm::vec3(xyz[i], xyz[i + 1], xyz[i + 2]));
    }
    m_.accessors[accessor].minValues = {lo.x, lo.y, lo.z};
    m_.accessors[accessor].maxValues = {hi.x, hi.y, hi.z};
  }

  void write_primitive(tinygltf::Primitive& prim, const PrimitiveOut& out) {
    auto& attrs = prim.attributes;
    int pos = add_accessor(out.positions, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER);
    glm::vec3 lo(std::numeric_limits<float>::max()), hi(std::numeric_limits<float>::lowest());
    for (const glm::vec3& p : out.positions) {
      lo = glm::min(lo, p);
      hi = glm::max(hi, p);
    }
    m_.accessors[pos].minValues = {lo.x, lo.y, lo.z};
    m_.accessors[pos].maxValues = {hi.x, hi.y, hi.z};
    attrs["POSITION"] = pos;
    if (!out.normals.empty()) {
      std::vector<glm::vec3> normals(out.normals.size());
      std::transform(out.normals.begin(), out.normals.end(), normals.begin(), unit_normal);
      attrs["NORMAL"] = add_accessor(normals, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER);
    }
    if (!out.uvs.empty())
      attrs["TEXCOORD_0"] = add_accessor(out.uvs, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, TINYGLTF_TARGET_ARRAY_BUFFER);
    if (out.influence_sets > 0) {
      std::vector<JointSet> joints = out.joints;
      std::vector<WeightSet> weights = out.weights;
      uint16_t max_joint = 0;
      for (std::size_t w = 0; w < joints.size(); ++w) {
        normalise_influences(joints[w], weights[w], out.influence_sets);
        for (uint16_t j : joints[w]) max_joint = std::max(max_joint, j);
      }
      // Set `set` of every wedge: 4 joints (stored as J) or 4 weights each.
      auto slots = [&](auto stored, const auto& from, int set) {
        std::vector<decltype(stored)> v(4 * from.size());
        for (std::size_t w = 0; w < from.size(); ++w)
          for (int k = 0; k < 4; ++k) v[4 * w + std::size_t(k)] = decltype(stored)(from[w][std::size_t(4 * set + k)]);
        return v;
      };
      for (int set = 0; set < out.influence_sets; ++set) {
        const std::string suffix = std::to_string(set);
        attrs["JOINTS_" + suffix] =
            max_joint < 256 ? add_accessor(slots(uint8_t{}, joints, set), TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                           TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER)
                            : add_accessor(slots(uint16_t{}, joints, set), TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                           TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
        attrs["WEIGHTS_" + suffix] = add_accessor(slots(float{}, weights, set), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                  TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
      }
    }
    for (const VertexAttribute& a : out.attributes) {
      const int accessor = add_attribute(a);
      if (a.target < 0) {
        attrs[a.name] = accessor;
      } else {
        if (std::size_t(a.target) >= prim.targets.size()) prim.targets.resize(std::size_t(a.target) + 1);
        prim.targets[std::size_t(a.target)][a.name] = accessor;
      }
    }
    // 16-bit indices where they fit (65535 is the primitive-restart value, never an index).
    if (out.positions.size() <= 0xffff) {
      std::vector<uint16_t> i16(out.indices.begin(), out.indices.end());
      prim.indices = add_accessor(i16, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR,
                                  TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    } else {
      prim.indices = add_accessor(out.indices, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                                  TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    }
    prim.mode = TINYGLTF_MODE_TRIANGLES;
  }

  // Writes the planned wedges into the original meshes and their LOD copies. A discrete level may
  // leave a primitive without faces: it is dropped from that mesh (no accessor may be empty).
  void write_mesh(int mesh_index, const std::map<Key, PrimitiveOut>& outs, int source_mesh) {
    tinygltf::Mesh& mesh = m_.meshes[mesh_index];
    std::vector<tinygltf::Primitive> prims;
    for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
      auto it = outs.find({source_mesh, int(pi)});
      if (it == outs.end()) {
        prims.push_back(std::move(mesh.primitives[pi]));
        continue;
      }
      if (it->second.indices.empty()) {
        if (mode_ == Mode::kContainer && mesh_index == source_mesh) fail("mesh ", source_mesh, " primitive ", pi, ": no faces");
        continue;
      }
      tinygltf::Primitive prim = std::move(mesh.primitives[pi]);
      write_primitive(prim, it->second);
      prims.push_back(std::move(prim));
    }
    if (prims.empty()) fail("mesh ", source_mesh, ": no triangles left at the chosen level");
    m_.meshes[mesh_index].primitives = std::move(prims);
  }

  void write_primitives() {
    for (int mi : touched_meshes_) write_mesh(mi, out_, mi);
    for (std::size_t k = 0; k < fractions_.size(); ++k)
      for (int mi : touched_meshes_) write_mesh(lod_mesh_.at({int(k), mi}), lod_out_[k], mi);
  }

  static Value u32(uint64_t x, const char* what) {
    if (x > uint64_t(std::numeric_limits<int>::max())) fail(what, ": ", x, " does not fit the JSON reader's ints");
    return Value(int(x));
  }

  void write_extension() {
    Value::Object ext;
    // The lowest version whose fields are used (docs/format.md): 2.3 for split costs, 2.2 for
    // more than 2 influence sets, 2.1 for carried attributes or morph targets (and morph poses),
    // else 2.0.
    int minor = 0;
    for (const ProgressiveMesh& pm : result_.domains) {
      if (!pm.attributes.empty()) minor = std::max(minor, 1);
      if (pm.influence_sets > 2) minor = std::max(minor, 2);
      if (!pm.costs.empty()) minor = std::max(minor, 3);
    }
    for (const PoseSpec& pose : result_.poses)
      if (pose.kind == PoseSpec::Kind::kMorph) minor = std::max(minor, 1);
    ext["version"] = Value(std::to_string(kFormatMajor) + "." + std::to_string(minor));
    Value::Array poses;
    for (const PoseSpec& pose : result_.poses) {
      Value::Object o;
      switch (pose.kind) {
        case PoseSpec::Kind::kBind:
          o["kind"] = Value(std::string("bind"));
          break;
        case PoseSpec::Kind::kFrame: {
          int clip = pose.clip;
          for (int removed : removed_animations_)
            if (removed < pose.clip) --clip;
          o["kind"] = Value(std::string("frame"));
          o["clip"] = Value(clip);
          o["time"] = finite(pose.time, "training pose time");
        } break;
        case PoseSpec::Kind::kExtreme:
          o["kind"] = Value(std::string("extreme"));
          o["joint"] = Value(pose.joint);
          o["axis"] = Value(pose.axis);
          o["angle"] = finite(pose.angle, "training pose angle");
          break;
        case PoseSpec::Kind::kMorph:
          o["kind"] = Value(std::string("morph"));
          o["target"] = Value(pose.target);
          break;
      }
      poses.push_back(Value(std::move(o)));
    }
    ext["poses"] = Value(std::move(poses));
    Value::Array domains;
    for (std::size_t d = 0; d < result_.domains.size(); ++d) {
      const ProgressiveMesh& pm = result_.domains[d];
      Value::Object o;
      o["skin"] = Value(pm.skin);
      o["vsplitCount"] = u32(pm.vsplit_count(), "vsplitCount");
      o["influenceSets"] = Value(pm.influence_sets);
      Value::Array prims;
      for (const PmPrimitive& p : pm.primitives) {
        Value::Object po;
        po["mesh"] = Value(p.mesh);
        po["primitive"] = Value(p.primitive);
        po["baseWedges"] = u32(p.base_wedges, "baseWedges");
        po["baseFaces"] = u32(p.base_faces, "baseFaces");
        prims.push_back(Value(std::move(po)));
      }
      o["primitives"] = Value(std::move(prims));
      std::vector<uint32_t> corners;
      corners.reserve(3 * pm.corners.size());
      for (const CornerChange& c : pm.corners) corners.insert(corners.end(), {c.corner, c.coarse, c.fine});
      o["baseIndices"] = array_view(pm.base_indices);
      o["cornerOffsets"] = array_view(pm.corner_offsets);
      o["corners"] = array_view(corners);
      o["faceOffsets"] = array_view(pm.face_offsets);
      o["faces"] = array_view(pm.face_wedges);
      o["errors"] = array_view(pm.errors);
      if (!pm.costs.empty()) o["costs"] = array_view(pm.costs);
      o["parents"] = array_view(pm.parent);
      domains.push_back(Value(std::move(o)));
    }
    ext["domains"] = Value(std::move(domains));
    m_.extensions[kExtensionName] = Value(std::move(ext));
    use_extension(kExtensionName);
  }

  // MSFT_lod: every original node that instances a rewritten mesh gets one orphan node per level,
  // with the same transform and skin. Coverage halves the fraction: an engine's default guess.
  void add_lod_nodes() {
    if (fractions_.empty()) return;
    const std::size_t original_nodes = m_.nodes.size();
    for (std::size_t n = 0; n < original_nodes; ++n) {
      if (!touched_meshes_.count(m_.nodes[n].mesh)) continue;
      Value::Array ids;
      for (std::size_t k = 0; k < fractions_.size(); ++k) {
        tinygltf::Node lod;
        const tinygltf::Node& base = m_.nodes[n];
        lod.name = (base.name.empty() ? "node" + std::to_string(n) : base.name) + "_LOD" + std::to_string(k + 1);
        lod.mesh = lod_mesh_.at({int(k), base.mesh});
        lod.skin = base.skin;
        lod.matrix = base.matrix;
        lod.translation = base.translation;
        lod.rotation = base.rotation;
        lod.scale = base.scale;
        ids.push_back(Value(int(m_.nodes.size())));
        m_.nodes.push_back(std::move(lod));
      }
      tinygltf::Node& node = m_.nodes[n];
      Value::Object lod_ext;
      lod_ext["ids"] = Value(std::move(ids));
      node.extensions["MSFT_lod"] = Value(std::move(lod_ext));
      Value::Array coverage;
      for (std::size_t k = 0; k < fractions_.size(); ++k) coverage.push_back(Value(0.5 * fractions_[k]));
      coverage.push_back(Value(0.0));
      Value::Object extras = node.extras.IsObject() ? node.extras.Get<Value::Object>() : Value::Object{};
      extras["MSFT_screencoverage"] = Value(std::move(coverage));
      node.extras = Value(std::move(extras));
    }
    use_extension("MSFT_lod");
  }

  void drop_unused_primitive_extensions() {
    for (const char* name : {"KHR_draco_mesh_compression", "FB_ngon_encoding"}) {
      bool used = false;
      for (const auto& mesh : m_.meshes)
        for (const auto& prim : mesh.primitives) used = used || prim.extensions.count(name);
      if (!used) erase_extension(name);
    }
  }

  // KHR_mesh_quantization stays only while some attribute (of a primitive not rewritten) is
  // still stored in a form core glTF does not allow.
  void drop_unused_quantization() {
    auto core = [&](const std::string& name, int index) {
      if (index < 0 || std::size_t(index) >= m_.accessors.size()) return true;
      const tinygltf::Accessor& a = m_.accessors[index];
      const bool fl = a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT;
      const bool unorm8_16 = a.normalized && (a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE ||
                                              a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
      if (name.rfind("TEXCOORD_", 0) == 0 || name.rfind("COLOR_", 0) == 0 || name.rfind("WEIGHTS_", 0) == 0)
        return fl || unorm8_16;
      if (name.rfind("JOINTS_", 0) == 0 || name.rfind("_", 0) == 0) return true;
      return fl;  // POSITION, NORMAL, TANGENT and every morph target attribute
    };
    for (const auto& mesh : m_.meshes)
      for (const auto& prim : mesh.primitives) {
        for (const auto& [name, a] : prim.attributes)
          if (!core(name, a)) return;
        for (const auto& target : prim.targets)
          for (const auto& [name, a] : target)
            if (!core("", a)) return;
      }
    erase_extension("KHR_mesh_quantization");
  }

  const Scene& scene_;
  const BuildResult& result_;
  Mode mode_;
  const std::vector<std::size_t>& levels_;
  const WriteOptions& options_;
  const std::string& output_path_;

  tinygltf::Model m_;
  std::vector<unsigned char> bin_;
  std::map<Key, PrimitiveOut> out_;
  std::vector<std::map<Key, PrimitiveOut>> lod_out_;  // per fraction
  std::vector<float> fractions_;                       // descending
  std::set<int> touched_meshes_;
  std::map<std::pair<int, int>, int> lod_mesh_;        // (fraction, source mesh) -> LOD mesh
  std::vector<bool> replaced_;
  std::vector<int> removed_animations_;
};

// What was serialised must load again with the reader the tools use, or it is not written: a
// file we cannot read back would fail every later step.
void check_reads_back(const std::string& bytes, bool container) {
  LoadOptions generous;
  generous.memory_budget = std::numeric_limits<std::size_t>::max() / 4;
  if (container) {
    auto back = load_container_from_memory(bytes.data(), bytes.size(), "the output", generous);
    if (!back) fail("the written container does not read back (", back.error().message, "); nothing written");
  } else {
    auto back = load_scene_from_memory(bytes.data(), bytes.size(), "the output", generous);
    if (!back) fail("the written file does not read back (", back.error().message, "); nothing written");
  }
}

// Serialises, checks the bytes read back, writes them to a temporary file beside `path`, then
// renames it over `path`.
void write_atomically(const tinygltf::Model& model, const std::string& path, bool container) {
  const bool binary = ends_with_glb(path);
  std::ostringstream serialised;
  {
    tinygltf::TinyGLTF gltf;
    gltf.SetImageWriter(keep_image_uri, nullptr);
    if (!gltf.WriteGltfSceneToStream(&model, serialised, !binary, binary)) fail("tinygltf could not serialise");
  }
  const std::string bytes = serialised.str();
  check_reads_back(bytes, container);
  std::string tmp = path + ".tmp-XXXXXX";
  int fd = mkstemp(tmp.data());
  if (fd < 0) fail("cannot create a temporary file beside it: ", std::strerror(errno));
  close(fd);
  try {
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) fail(tmp, ": cannot open for writing");
      out.write(bytes.data(), std::streamsize(bytes.size()));
      out.flush();
      if (!out) fail(tmp, ": write failed (disk full?)");
    }
    // mkstemp makes the file private; give it the permissions a plain create would (or keep
    // those of the file it replaces).
    std::error_code ec;
    fs::perms perms;
    if (fs::exists(path, ec)) {
      perms = fs::status(path, ec).permissions();
    } else {
      mode_t mask = umask(0);
      umask(mask);
      perms = fs::perms(0666 & ~mask);
    }
    fs::permissions(tmp, perms, ec);
    fs::rename(tmp, path, ec);
    if (ec) fail("cannot rename the temporary file into place: ", ec.message());
  } catch (...) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw;
  }
}

Expected<bool> write_document(const Scene& scene, const BuildResult& result, DocumentWriter::Mode mode,
                              const std::vector<std::size_t>& levels, const WriteOptions& options,
                              const std::string& path) {
  try {
    DocumentWriter writer(scene, result, mode, levels, options, path);
    write_atomically(writer.build(), path, mode == DocumentWriter::Mode::kContainer);
  } catch (const Failure& f) {
    return Error{path + ": " + f.what()};
  } catch (const std::exception& e) {
    return Error{path + ": " + e.what()};
  }
  return true;
}

}  // namespace

Expected<bool> write_container(const Scene& scene, const BuildResult& result, const std::string& path,
                               const WriteOptions& options) {
  return write_document(scene, result, DocumentWriter::Mode::kContainer, {}, options, path);
}

Expected<bool> write_single_level(const Scene& scene, const BuildResult& result,
                                  const std::vector<std::size_t>& levels, const std::string& path) {
  return write_document(scene, result, DocumentWriter::Mode::kSingleLevel, levels, {}, path);
}

}  // namespace pm
