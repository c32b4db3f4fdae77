#include "document_gate.h"

#include <optional>
#include <string_view>

#include <nlohmann/json.hpp>

#include "pm/container.h"

namespace pm {
namespace {

using json = nlohmann::json;

[[noreturn]] void fail(const std::string& message) { throw Failure(message); }

// The fields of one object in buffers, bufferViews, accessors or images that the gate reads.
// Numbers are kept as JSON values (null: absent or not a number) so that a message prints them
// as the document has them; a key given twice counts with its last value, as in a DOM.
struct Element {
  std::size_t index = 0;
  json sizes[4];                          // byteOffset, byteLength, byteStride, count
  json sparse_count, sparse_offsets[2];   // sparse.count, sparse.indices/values.byteOffset
  std::optional<std::string> uri;
  bool empty() const {
    for (const json& v : sizes)
      if (!v.is_null()) return false;
    return sparse_count.is_null() && sparse_offsets[0].is_null() && sparse_offsets[1].is_null() && !uri;
  }
};

constexpr const char* kSizeKeys[4] = {"byteOffset", "byteLength", "byteStride", "count"};
constexpr const char* kSparseParts[2] = {"indices", "values"};  // sparse.indices, sparse.values
enum List { kBuffers, kBufferViews, kAccessors, kImages, kListCount };
constexpr const char* kListNames[kListCount] = {"buffers", "bufferViews", "accessors", "images"};
constexpr const char* kListSingular[kListCount] = {"buffer", "bufferView", "accessor", "image"};

// What the gate reads from the document, gathered from the events of nlohmann's SAX parser in one
// pass over it: no DOM is built (tinygltf parses the text again
// into its own). The depth is that of nlohmann's parser callback: the arrays/objects open around
// an event. Past the limit the pass goes on (it is iterative) only so that a glTF 1.0 document is
// still told as such.
class Facts {
 public:
  bool object = false;                       // the document is an object
  std::optional<std::string> asset_version;  // asset.version, where asset is an object and it a string
  std::vector<std::string> required;         // its strings
  std::vector<Element> lists[kListCount];    // only the objects that hold a field read here
  std::string too_deep, syntax_error;        // the first of each ("": none)

  bool gltf1() const {
    if (!object) return false;
    if (asset_version) return asset_version->rfind("1", 0) == 0;
    // glTF 1.0 has dictionaries where 2.0 has arrays: meshes, accessors, nodes, buffers.
    return dictionary_[kMeshesKey] || dictionary_[kListKey + kAccessors] || dictionary_[kNodesKey] ||
           dictionary_[kListKey + kBuffers];
  }

  // The events, in document order (the depth is checked at each but a close).
  void open(bool is_object) {
    check_depth();
    Frame child{Role::kOther, is_object};
    if (frames_.empty()) {
      if (is_object) child.role = Role::kRoot, object = true;
      frames_.push_back(child);
      return;
    }
    Frame& f = frames_.back();
    if (!f.is_object) {
      const std::size_t index = f.items++;
      if (f.role == Role::kList && is_object) {
        child.role = Role::kElement;
        element_list_ = f.slot;
        lists[f.slot].push_back(Element{});
        lists[f.slot].back().index = index;
      }
      frames_.push_back(child);
      return;
    }
    switch (f.role) {
      case Role::kRoot:
        if (f.key == kAssetKey && is_object) child.role = Role::kAsset;
        if (f.key == kRequiredKey && !is_object) child.role = Role::kRequired;
        if (is_list_key(f.key) && !is_object) child.role = Role::kList, child.slot = f.key - kListKey;
        if (f.key >= kListKey && is_object) dictionary_[f.key] = true;
        break;
      case Role::kElement:
        if (f.key == kSparseKey && is_object) child.role = Role::kSparse;
        break;
      case Role::kSparse:
        if (f.key >= kPartKey && is_object) child.role = Role::kSparsePart, child.slot = f.key - kPartKey;
        break;
      default: break;
    }
    frames_.push_back(child);
  }

  void close() {
    if (frames_.back().role == Role::kElement && element().empty()) lists[element_list_].pop_back();
    frames_.pop_back();
  }

  void key(std::string_view k) {
    check_depth();
    Frame& f = frames_.back();
    f.key = key_code(f.role, k);
    forget(f);
  }
  void string(std::string_view v) {
    check_depth();
    if (frames_.empty()) return;
    Frame& f = frames_.back();
    if (!f.is_object) {
      ++f.items;
      if (f.role == Role::kRequired) required.emplace_back(v);
    } else if (f.role == Role::kAsset && f.key == kVersionKey) {
      asset_version = std::string(v);
    } else if (f.role == Role::kElement && f.key == kUriKey) {
      element().uri = std::string(v);
    }
  }
  // A number, true, false or null: where a number is kept, the place for it (else nullptr).
  json* scalar() {
    check_depth();
    if (frames_.empty()) return nullptr;
    Frame& f = frames_.back();
    if (!f.is_object) {
      ++f.items;
      return nullptr;
    }
    if (f.role == Role::kElement && is_size_key(f.key)) return &element().sizes[f.key];
    if (f.role == Role::kSparse && f.key == kCountKey) return &element().sparse_count;
    if (f.role == Role::kSparsePart && f.key == kOffsetKey) return &element().sparse_offsets[f.slot];
    return nullptr;
  }

 private:
  enum class Role { kOther, kRoot, kAsset, kRequired, kList, kElement, kSparse, kSparsePart };
  // Key codes (Frame::key), by the role of the object holding the key; kNone: not read here.
  static constexpr int kNone = -1;
  // In the root: asset, extensionsRequired, a list (+ List), meshes, nodes.
  static constexpr int kAssetKey = 0, kRequiredKey = 1, kListKey = 2, kMeshesKey = kListKey + kListCount,
                       kNodesKey = kMeshesKey + 1;
  // In an element: kSizeKeys (0..3), uri, sparse. In sparse: count, indices / values (+ part). In
  // asset: version. In a sparse part: byteOffset.
  static constexpr int kUriKey = 4, kSparseKey = 5, kCountKey = 0, kPartKey = 1, kVersionKey = 0, kOffsetKey = 0;
  static bool is_list_key(int key) { return key >= kListKey && key < kListKey + kListCount; }
  static bool is_size_key(int key) { return key >= 0 && key < 4; }
  struct Frame {
    Role role;
    bool is_object;
    int slot = kNone;       // kList: the list; kSparsePart: the part
    int key = kNone;        // objects: the current key's code
    std::size_t items = 0;  // arrays: elements so far
  };

  void check_depth() {
    if (frames_.size() > std::size_t(kMaxJsonDepth) && too_deep.empty())
      too_deep = json_too_deep_message();
  }

  static int key_code(Role role, std::string_view k) {
    auto find = [&](const char* const* names, int count) {
      for (int i = 0; i < count; ++i)
        if (k == names[i]) return i;
      return kNone;
    };
    switch (role) {
      case Role::kRoot: {
        if (k == "asset") return kAssetKey;
        if (k == "extensionsRequired") return kRequiredKey;
        const int list = find(kListNames, kListCount);
        if (list != kNone) return kListKey + list;
        return k == "meshes" ? kMeshesKey : k == "nodes" ? kNodesKey : kNone;
      }
      case Role::kAsset: return k == "version" ? kVersionKey : kNone;
      case Role::kElement: {
        const int size = find(kSizeKeys, 4);
        if (size != kNone) return size;
        return k == "uri" ? kUriKey : k == "sparse" ? kSparseKey : kNone;
      }
      case Role::kSparse: {
        if (k == "count") return kCountKey;
        const int part = find(kSparseParts, 2);
        return part == kNone ? kNone : kPartKey + part;
      }
      case Role::kSparsePart: return k == "byteOffset" ? kOffsetKey : kNone;
      default: return kNone;
    }
  }

  Element& element() { return lists[element_list_].back(); }

  // A key given again replaces its earlier value: forget what that recorded.
  void forget(const Frame& f) {
    switch (f.role) {
      case Role::kRoot:
        if (f.key == kAssetKey) asset_version.reset();
        if (f.key == kRequiredKey) required.clear();
        if (is_list_key(f.key)) lists[f.key - kListKey].clear();
        if (f.key >= kListKey) dictionary_[f.key] = false;
        break;
      case Role::kAsset:
        if (f.key == kVersionKey) asset_version.reset();
        break;
      case Role::kElement:
        if (is_size_key(f.key)) element().sizes[f.key] = json();
        if (f.key == kUriKey) element().uri.reset();
        if (f.key == kSparseKey) element().sparse_count = element().sparse_offsets[0] = element().sparse_offsets[1] = json();
        break;
      case Role::kSparse:
        if (f.key == kCountKey) element().sparse_count = json();
        if (f.key >= kPartKey) element().sparse_offsets[f.key - kPartKey] = json();
        break;
      case Role::kSparsePart:
        if (f.key == kOffsetKey) element().sparse_offsets[f.slot] = json();
        break;
      default: break;
    }
  }

  std::vector<Frame> frames_;
  int element_list_ = 0;       // the list of the element being read
  bool dictionary_[kNodesKey + 1] = {};  // per root key: its value is an object
};

// nlohmann's SAX parser feeding Facts.
class NlohmannEvents : public nlohmann::json_sax<json> {
 public:
  explicit NlohmannEvents(Facts& facts) : facts_(facts) {}
  bool null() override { return value(json()); }
  bool boolean(bool v) override { return value(json(v)); }
  bool number_integer(number_integer_t v) override { return value(json(v)); }
  bool number_unsigned(number_unsigned_t v) override { return value(json(v)); }
  bool number_float(number_float_t v, const string_t&) override { return value(json(v)); }
  bool string(string_t& v) override { return facts_.string(v), true; }
  bool binary(binary_t&) override { return value(json()); }  // (JSON text has none)
  bool start_object(std::size_t) override { return facts_.open(true), true; }
  bool start_array(std::size_t) override { return facts_.open(false), true; }
  bool key(string_t& k) override { return facts_.key(k), true; }
  bool end_object() override { return facts_.close(), true; }
  bool end_array() override { return facts_.close(), true; }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception& e) override {
    facts_.syntax_error = e.what();
    return false;
  }

 private:
  bool value(json v) {
    if (json* slot = facts_.scalar(); slot && v.is_number()) *slot = std::move(v);
    return true;
  }
  Facts& facts_;
};

// The facts of the document, from nlohmann's SAX parser.
Facts read_facts(const unsigned char* text, std::size_t size) {
  Facts facts;
  NlohmannEvents events(facts);
  json::sax_parse(text, text + size, &events);
  return facts;
}

// tinygltf reads these as unsigned (a negative byteOffset becomes 0 and the data of another
// attribute is read): refuse them here, where the sign is still visible.
void check_non_negative(const Facts& facts) {
  for (int list : {kBuffers, kBufferViews, kAccessors})
    for (const Element& e : facts.lists[list]) {
      auto check = [&](const json& v, const char* key, const char* where) {
        if (v.is_number() && v.get<double>() < 0)
          fail(std::string(kListSingular[list]) + " " + std::to_string(e.index) + where + ": " + key + " " + v.dump() +
               " is negative");
      };
      for (int k = 0; k < 4; ++k) check(e.sizes[k], kSizeKeys[k], "");
      check(e.sparse_count, "count", " sparse");
      check(e.sparse_offsets[0], "byteOffset", " sparse indices");
      check(e.sparse_offsets[1], "byteOffset", " sparse values");
    }
}

std::string join_path(const std::string& dir, const std::string& file) {  // as tinygltf joins
  if (dir.empty()) return file;
  return dir.back() == '/' ? dir + file : dir + "/" + file;
}

bool supported_required_extension(const std::string& name) {
  // Material extensions only change how surfaces look; the geometry and skin are readable
  // without them. Compressed and quantised data is decoded on import (decode.cpp). Our own
  // extension is what our tools read.
  return name.rfind("KHR_materials_", 0) == 0 || name == "KHR_texture_transform" || name == "KHR_mesh_quantization" ||
         name == "KHR_draco_mesh_compression" || name == "EXT_meshopt_compression" || name == kExtensionName;
}

// Fails naming the first extension in extensionsRequired that the importer cannot honour.
void check_required_extensions(const std::vector<std::string>& required) {
  for (const std::string& ext : required)
    if (!supported_required_extension(ext)) fail("extensionsRequired lists " + ext + ", which is not supported");
}

}  // namespace

DocumentGate::DocumentGate(const unsigned char* text, std::size_t size, const std::string& base_dir, uint64_t budget,
                           bool refuse_gltf1)
    : budget_left_(budget) {
  const Facts facts = read_facts(text, size);
  if (!facts.syntax_error.empty()) fail(facts.too_deep.empty() ? facts.syntax_error : facts.too_deep);
  // glTF 1.0 gets that said, not the 2.0 checks' complaint about what it lacks.
  if (refuse_gltf1 && facts.gltf1()) fail("glTF 1.0 is not supported (only glTF 2.0 is read)");
  if (!facts.too_deep.empty()) fail(facts.too_deep);
  if (!facts.object) fail("the glTF JSON is not an object");
  check_required_extensions(facts.required);
  check_non_negative(facts);

  const InputFolder folder(base_dir);
  for (int list : {kBuffers, kImages}) {
    const bool image = list == kImages;
    for (const Element& e : facts.lists[list]) {
      if (!e.uri) continue;
      const std::string& uri = *e.uri;
      if (uri.rfind("data:", 0) == 0) continue;  // embedded: tinygltf decodes it
      const std::string label = std::string(kListSingular[list]) + " " + std::to_string(e.index) + " uri '" + uri + "'";
      // An image need not be readable (the uri is kept as it is); a buffer must be.
      if (image && base_dir.empty()) continue;
      Approved a;
      a.label = label;
      a.image = image;
      try {
        a.path = folder.resolve(uri, /*missing_ok=*/image);
      } catch (const Failure& f) {
        fail(label + ": " + f.what());
      }
      if (a.path.empty()) continue;  // a missing image: tinygltf warns
      if (!image) {
        const json& length = e.sizes[1];
        if (!length.is_number_unsigned()) continue;  // tinygltf names it
        a.bytes = length.get<uint64_t>();
        if (a.bytes > budget_left_)
          fail(label + ": byteLength " + std::to_string(a.bytes) + " is over the memory budget (" +
               std::to_string(budget_left_) + " bytes left)");
        budget_left_ -= a.bytes;
      }
      approved_[join_path(base_dir, decode_uri(uri))] = a;
    }
  }
}

tinygltf::FsCallbacks DocumentGate::callbacks() { return {&exists, &expand, &read, &write, this}; }

bool DocumentGate::exists(const std::string& path, void* self) {
  return static_cast<DocumentGate*>(self)->approved_.count(path) > 0;
}

bool DocumentGate::read(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* self) {
  auto* gate = static_cast<DocumentGate*>(self);
  const auto it = gate->approved_.find(path);
  std::string message;
  if (it == gate->approved_.end()) {
    message = "'" + path + "' is not a file the document may read";
  } else {
    const Approved& a = it->second;
    try {
      if (a.image) {
        auto bytes = read_input_file(a.path, gate->budget_left_);
        if (!bytes) throw Failure(bytes.error().message.substr(a.path.size() + 2));
        gate->budget_left_ -= bytes->size();
        *out = std::move(*bytes);
      } else {
        *out = InputFolder::read_prefix(a.path, a.bytes);
      }
      return true;
    } catch (const std::exception& e) {
      message = a.label + ": " + e.what();
    }
  }
  if (gate->read_error_.empty()) gate->read_error_ = message;
  if (err) *err += message + "\n";
  return false;
}

}  // namespace pm
