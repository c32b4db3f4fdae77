#include "document_gate.h"

#include <nlohmann/json.hpp>

#include "pm/container.h"

namespace pm {
namespace {

using json = nlohmann::json;

[[noreturn]] void fail(const std::string& message) { throw Failure(message); }

json parse_limited(const unsigned char* data, std::size_t size) {
  const json::parser_callback_t limit = [](int depth, json::parse_event_t, json&) {
    if (depth > kMaxJsonDepth)
      fail("JSON nests arrays/objects deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    return true;
  };
  try {
    return json::parse(data, data + size, limit);
  } catch (const json::exception& e) {
    fail(e.what());
  }
}

// tinygltf reads these as unsigned (a negative byteOffset becomes 0 and the data of another
// attribute is read): refuse them here, where the sign is still visible.
void check_non_negative(const json& doc) {
  auto check = [](const json& object, const char* key, const std::string& label) {
    if (!object.is_object()) return;
    const auto it = object.find(key);
    if (it != object.end() && it->is_number() && it->get<double>() < 0)
      fail(label + ": " + key + " " + it->dump() + " is negative");
  };
  for (const auto& [array, singular] : {std::pair{"buffers", "buffer"}, {"bufferViews", "bufferView"},
                                        {"accessors", "accessor"}}) {
    const auto it = doc.find(array);
    if (it == doc.end() || !it->is_array()) continue;
    for (std::size_t i = 0; i < it->size(); ++i) {
      const json& o = (*it)[i];
      const std::string label = std::string(singular) + " " + std::to_string(i);
      for (const char* key : {"byteOffset", "byteLength", "byteStride", "count"}) check(o, key, label);
      if (o.is_object() && o.contains("sparse") && o["sparse"].is_object()) {
        const json& s = o["sparse"];
        check(s, "count", label + " sparse");
        for (const char* part : {"indices", "values"})
          if (s.contains(part)) check(s[part], "byteOffset", label + " sparse " + part);
      }
    }
  }
}

std::string join_path(const std::string& dir, const std::string& file) {  // as tinygltf joins
  if (dir.empty()) return file;
  return dir.back() == '/' ? dir + file : dir + "/" + file;
}

}  // namespace

bool supported_required_extension(const std::string& name) {
  // Material extensions only change how surfaces look; the geometry and skin are readable
  // without them. Compressed and quantised data is decoded on import (decode.cpp). Our own
  // extension is what our tools read.
  return name.rfind("KHR_materials_", 0) == 0 || name == "KHR_texture_transform" || name == "KHR_mesh_quantization" ||
         name == "KHR_draco_mesh_compression" || name == "EXT_meshopt_compression" || name == kExtensionName;
}

void check_required_extensions(const std::vector<std::string>& required) {
  for (const std::string& ext : required)
    if (!supported_required_extension(ext)) fail("extensionsRequired lists " + ext + ", which is not supported");
}

DocumentGate::DocumentGate(const unsigned char* text, std::size_t size, const std::string& base_dir, uint64_t budget)
    : budget_left_(budget) {
  const json doc = parse_limited(text, size);
  if (!doc.is_object()) fail("the glTF JSON is not an object");
  if (doc.contains("extensionsRequired") && doc["extensionsRequired"].is_array()) {
    std::vector<std::string> required;
    for (const json& e : doc["extensionsRequired"])
      if (e.is_string()) required.push_back(e.get<std::string>());
    check_required_extensions(required);
  }
  check_non_negative(doc);

  const InputFolder folder(base_dir);
  for (const auto& [array, singular] : {std::pair{"buffers", "buffer"}, {"images", "image"}}) {
    const bool image = std::string(singular) == "image";
    const auto it = doc.find(array);
    if (it == doc.end() || !it->is_array()) continue;
    for (std::size_t i = 0; i < it->size(); ++i) {
      const json& o = (*it)[i];
      if (!o.is_object() || !o.contains("uri") || !o["uri"].is_string()) continue;
      const std::string uri = o["uri"].get<std::string>();
      if (uri.rfind("data:", 0) == 0) continue;  // embedded: tinygltf decodes it
      const std::string label = std::string(singular) + " " + std::to_string(i) + " uri '" + uri + "'";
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
        const auto length = o.find("byteLength");
        if (length == o.end() || !length->is_number_unsigned()) continue;  // tinygltf names it
        a.bytes = length->get<uint64_t>();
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
