// Small glTF documents written inside a test: one base64 data-URI buffer, with bufferViews and
// accessors appended in order, and the rest of the JSON (meshes, nodes, ...) given as text.
#pragma once
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "pm/gltf_import.h"

namespace pm::test {

inline std::string base64(const std::string& bytes) {
  static const char* digits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 2]));
    out += digits[(v >> 18) & 63];
    out += digits[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? digits[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? digits[v & 63] : '=';
  }
  return out;
}

class GltfText {
 public:
  static constexpr int kByte = 5120, kUByte = 5121, kShort = 5122, kUShort = 5123, kUInt = 5125, kFloat = 5126;

  // Appends raw bytes as a new bufferView (4-byte aligned); returns its index.
  template <class T>
  int view(const std::vector<T>& data, int stride = 0) {
    while (bin_.size() % 4) bin_ += '\0';
    std::string v = "{\"buffer\":0,\"byteOffset\":" + std::to_string(bin_.size()) +
                    ",\"byteLength\":" + std::to_string(data.size() * sizeof(T));
    if (stride) v += ",\"byteStride\":" + std::to_string(stride);
    views_.push_back(v + "}");
    bin_.append(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(T));
    return int(views_.size()) - 1;
  }

  // Adds an accessor; `extra` is spliced into its JSON object (",\"normalized\":true", sparse, ...).
  // view < 0 leaves bufferView out.
  int accessor(int view, int component, size_t count, const std::string& type, const std::string& extra = "") {
    std::string a = "{";
    if (view >= 0) a += "\"bufferView\":" + std::to_string(view) + ",";
    a += "\"componentType\":" + std::to_string(component) + ",\"count\":" + std::to_string(count) +
         ",\"type\":\"" + type + "\"" + extra + "}";
    accessors_.push_back(a);
    return int(accessors_.size()) - 1;
  }

  // A tightly packed accessor over new data; the count follows from the type's width.
  template <class T>
  int data(const std::vector<T>& values, int component, const std::string& type, const std::string& extra = "") {
    const size_t width = type == "SCALAR" ? 1 : type == "VEC2" ? 2 : type == "VEC3" ? 3 : type == "VEC4" ? 4 : 16;
    return accessor(view(values), component, values.size() / width, type, extra);
  }
  int floats(const std::vector<float>& values, const std::string& type) { return data(values, kFloat, type); }

  std::string json(const std::string& body) const {
    std::string j = "{\"asset\":{\"version\":\"2.0\"}";
    if (!bin_.empty())
      j += ",\"buffers\":[{\"byteLength\":" + std::to_string(bin_.size()) +
           ",\"uri\":\"data:application/octet-stream;base64," + base64(bin_) + "\"}]";
    j += list("bufferViews", views_) + list("accessors", accessors_);
    if (!body.empty()) j += "," + body;
    return j + "}";
  }

  // The same document with its buffer as the external file `uri` (the caller writes bin() there).
  std::string json_external(const std::string& body, const std::string& uri) const {
    std::string j = json(body);
    const std::string embedded = "\"uri\":\"data:application/octet-stream;base64," + base64(bin_) + "\"";
    return j.replace(j.find(embedded), embedded.size(), "\"uri\":\"" + uri + "\"");
  }
  const std::string& bin() const { return bin_; }

  Expected<Scene> load(const std::string& body, const LoadOptions& options = {}) const {
    const std::string j = json(body);
    return load_scene_from_memory(j.data(), j.size(), "test.gltf", options);
  }

 private:
  static std::string list(const std::string& name, const std::vector<std::string>& items) {
    if (items.empty()) return "";
    std::string out = ",\"" + name + "\":[";
    for (size_t i = 0; i < items.size(); ++i) out += (i ? "," : "") + items[i];
    return out + "]";
  }

  std::string bin_;
  std::vector<std::string> views_, accessors_;
};

}  // namespace pm::test
