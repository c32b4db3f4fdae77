// Compressed geometry decoded into plain buffer data. Every count, offset and stride comes from an
// untrusted document and is checked before a decoder sees it.
#include "decode.h"

#include <algorithm>
#include <cstring>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <draco/compression/decode.h>
#include <meshoptimizer.h>
#include <nlohmann/json.hpp>

#include "pm/error.h"

namespace pm {
namespace {

constexpr const char* kMeshopt = "EXT_meshopt_compression";
constexpr const char* kDraco = "KHR_draco_mesh_compression";

[[noreturn]] void fail(const std::string& message) { throw Failure(message); }

bool fits(uint64_t a, uint64_t b, uint64_t limit) { return a <= limit && b <= limit - a; }

// An integer member of an extension object, `fallback` when absent; fails when not a
// non-negative integer.
uint64_t member(const tinygltf::Value& object, const char* name, const std::string& label, int64_t fallback = -1) {
  if (!object.Has(name)) {
    if (fallback < 0) fail(label + ": '" + name + "' is missing");
    return uint64_t(fallback);
  }
  const tinygltf::Value& v = object.Get(name);
  double d = -1.0;
  if (v.IsInt())
    d = v.Get<int>();
  else if (v.IsNumber())
    d = v.GetNumberAsDouble();
  if (!(d >= 0.0 && d <= 9.0e15 && d == double(uint64_t(d))))
    fail(label + ": '" + name + "' is not a non-negative integer");
  return uint64_t(d);
}

std::string text_member(const tinygltf::Value& object, const char* name, const char* fallback) {
  if (!object.Has(name)) return fallback;
  const tinygltf::Value& v = object.Get(name);
  return v.IsString() ? v.Get<std::string>() : std::string("(not a string)");
}

// What a Draco mesh stream declares ahead of its data: read here so that the memory libdraco will
// size from it (its corner table, faces and attribute values) is bounded before it is called.
// The layout is that of draco's decoder (PointCloudDecoder::Decode: header, optional metadata,
// then MeshSequentialDecoder / MeshEdgebreakerDecoderImpl::DecodeConnectivity).
struct DracoCounts {
  bool known = false;  // false: not a mesh stream this reader can size (libdraco then says why)
  uint64_t faces = 0;
  uint64_t points = 0;  // sequential: the stream's points; edgebreaker: encoded + split vertices
};

class DracoHeaderReader {
 public:
  DracoHeaderReader(const unsigned char* data, std::size_t size) : p_(data), end_(data + size) {}

  DracoCounts read() {
    DracoCounts out;
    if (left() < 11 || std::memcmp(p_, "DRACO", 5) != 0) return out;
    const unsigned major = p_[5], minor = p_[6], type = p_[7], method = p_[8];
    const unsigned flags = unsigned(p_[9]) | unsigned(p_[10]) << 8;
    p_ += 11;
    version_ = major * 256 + minor;
    if (type != 1 || (method != 0 && method != 1)) return out;  // not a mesh (or unknown): draco says
    if (version_ >= 0x0103 && (flags & 0x8000) && !skip_metadata()) return out;
    uint64_t faces = 0, points = 0;
    if (method == 0) {  // sequential
      if (!number(0x0202, faces) || !number(0x0202, points)) return out;
    } else {            // edgebreaker: traversal decoder type first
      uint64_t skip = 0, vertices = 0, symbols = 0, split = 0;
      if (!byte(skip)) return out;
      if (version_ < 0x0202 && !number(0x0200, skip)) return out;  // num_new_vertices
      uint64_t attribute_data = 0;
      if (!number(0x0200, vertices) || !number(0x0200, faces) || !byte(attribute_data) || !number(0x0200, symbols) ||
          !number(0x0200, split))
        return out;
      points = vertices + split;
    }
    out.known = true;
    out.faces = faces;
    out.points = points;
    return out;
  }

 private:
  std::size_t left() const { return std::size_t(end_ - p_); }
  bool byte(uint64_t& v) {
    if (!left()) return false;
    v = *p_++;
    return true;
  }
  // A uint32: little-endian before version `varint_from`, LEB128 (at most 5 bytes) from it.
  bool number(unsigned varint_from, uint64_t& v) {
    if (version_ < varint_from) {
      if (left() < 4) return false;
      v = uint64_t(p_[0]) | uint64_t(p_[1]) << 8 | uint64_t(p_[2]) << 16 | uint64_t(p_[3]) << 24;
      p_ += 4;
      return true;
    }
    return varint(v);
  }
  bool varint(uint64_t& v) {
    v = 0;
    for (int i = 0; i < 5; ++i) {
      if (!left()) return false;
      const unsigned char b = *p_++;
      v |= uint64_t(b & 0x7f) << (7 * i);
      if (!(b & 0x80)) return v <= 0xffffffffu;
    }
    return false;
  }
  bool skip(uint64_t n) {
    if (n > left()) return false;
    p_ += n;
    return true;
  }
  // MetadataDecoder::DecodeGeometryMetadata: attribute metadata, then the geometry's; each a tree
  // of (name,) entries and sub-metadata, walked with a count of those still to read.
  bool skip_metadata() {
    uint64_t attributes = 0;
    if (!varint(attributes)) return false;
    for (uint64_t i = 0; i <= attributes; ++i) {
      uint64_t id = 0;
      if (i < attributes && !varint(id)) return false;
      uint64_t pending = 1;
      bool root = true;
      while (pending) {
        --pending;
        uint64_t n = 0;
        if (!root && (!byte(n) || !skip(n))) return false;  // the sub-metadata's name
        root = false;
        uint64_t entries = 0;
        if (!varint(entries)) return false;
        for (uint64_t e = 0; e < entries; ++e) {
          uint64_t length = 0;
          if (!byte(length) || !skip(length) || !varint(length) || length == 0 || !skip(length)) return false;
        }
        uint64_t subs = 0;
        if (!varint(subs) || subs > left()) return false;
        pending += subs;
      }
    }
    return true;
  }

  const unsigned char* p_;
  const unsigned char* end_;
  unsigned version_ = 0;
};

// What libdraco may be asked to hold for a stream of `length` bytes: a stream holds at most this
// many faces and points per byte (the best real encoders reach about 8 faces per byte; a
// 23-byte header declaring 120M faces made libdraco size a 2.7 GB corner table), and decoding
// takes about this much per face and per point (corner table, faces, attribute values).
constexpr uint64_t kDracoItemsPerByte = 256;
constexpr uint64_t kDracoBytesPerFace = 128, kDracoBytesPerPoint = 128;

// The fewest bytes meshoptimizer's decoders (codec version 0, the one EXT_meshopt_compression
// defines) accept for `count` elements of `stride` bytes: they refuse shorter streams, but only
// after the output exists. ATTRIBUTES: a header byte, per block of up to 256 vertices (8 KB) two
// bits per 16 vertices of each byte of the stride, and a tail of max(stride, 32) bytes;
// TRIANGLES: a header byte, a code byte per triangle and a 16-byte tail; INDICES: a header byte,
// at least a byte per index and a 4-byte tail.
uint64_t meshopt_min_length(const std::string& mode, uint64_t count, uint64_t stride) {
  if (mode == "ATTRIBUTES") {
    const uint64_t block = std::min<uint64_t>(256, (8192 / stride) & ~uint64_t(15));
    auto header = [](uint64_t vertices) { return ((vertices + 15) / 16 + 3) / 4; };
    const uint64_t full = count / block, rest = count % block;
    return 1 + stride * (full * header(block) + (rest ? header(rest) : 0)) + std::max<uint64_t>(stride, 32);
  }
  if (mode == "TRIANGLES") return 1 + count / 3 + 16;
  return 1 + count + 4;
}

class Decoder {
 public:
  Decoder(tinygltf::Model& model, uint64_t& budget, const std::set<std::pair<int, int>>* metadata_only)
      : m_(model), budget_(budget), metadata_only_(metadata_only) {
    if (!metadata_only_) return;
    // The views of the metadata-only primitives' accessors (range-checked names only: a bad
    // index is left for the importer to name).
    auto add = [&](int accessor) {
      if (accessor >= 0 && std::size_t(accessor) < m_.accessors.size()) {
        skip_views_.insert(m_.accessors[std::size_t(accessor)].bufferView);
        const auto& sp = m_.accessors[std::size_t(accessor)].sparse;
        if (sp.isSparse) skip_views_.insert({sp.indices.bufferView, sp.values.bufferView});
      }
    };
    for (const auto& [mi, pi] : *metadata_only_) {
      if (mi < 0 || std::size_t(mi) >= m_.meshes.size() || pi < 0 || std::size_t(pi) >= m_.meshes[std::size_t(mi)].primitives.size())
        continue;
      const tinygltf::Primitive& p = m_.meshes[std::size_t(mi)].primitives[std::size_t(pi)];
      for (const auto& [name, a] : p.attributes) add(a);
      add(p.indices);
      for (const auto& target : p.targets)
        for (const auto& [name, a] : target) add(a);
    }
  }

  std::vector<int> stream_views() const { return {stream_views_.begin(), stream_views_.end()}; }

  void run() {
    const bool meshopt = uses(kMeshopt), draco = uses(kDraco);
    // Compressed data the document does not declare: said as such (tinygltf leaves such an
    // object's accessors without data, and the importer would name those instead).
    if (!meshopt)
      for (std::size_t v = 0; v < m_.bufferViews.size(); ++v)
        if (m_.bufferViews[v].extensions.count(kMeshopt))
          fail(std::string("extensionsUsed lacks ") + kMeshopt + ", which bufferView " + std::to_string(v) + " uses");
    if (!draco)
      for (std::size_t mi = 0; mi < m_.meshes.size(); ++mi)
        for (std::size_t pi = 0; pi < m_.meshes[mi].primitives.size(); ++pi)
          if (m_.meshes[mi].primitives[pi].extensions.count(kDraco))
            fail(std::string("extensionsUsed lacks ") + kDraco + ", which mesh " + std::to_string(mi) + " primitive " +
                 std::to_string(pi) + " uses");
    if (!meshopt && !draco) return;
    // The decoded bytes go to a buffer appended here: a view naming a buffer past the document's
    // own would otherwise read them (inverse bind matrices taken from decoded positions).
    for (std::size_t v = 0; v < m_.bufferViews.size(); ++v)
      if (m_.bufferViews[v].buffer < 0 || std::size_t(m_.bufferViews[v].buffer) >= m_.buffers.size())
        fail("bufferView " + std::to_string(v) + ": buffer " + std::to_string(m_.bufferViews[v].buffer) +
             " does not exist");
    out_buffer_ = int(m_.buffers.size());
    m_.buffers.emplace_back();
    // Meshopt first: a Draco stream could in principle sit in a meshopt-compressed view.
    if (meshopt)
      for (std::size_t v = 0; v < m_.bufferViews.size(); ++v) decode_view(v);
    if (draco)
      for (std::size_t mi = 0; mi < m_.meshes.size(); ++mi)
        for (std::size_t pi = 0; pi < m_.meshes[mi].primitives.size(); ++pi) decode_primitive(mi, pi);
    for (const char* name : {kMeshopt, kDraco}) {
      m_.extensions.erase(name);
      for (auto* list : {&m_.extensionsUsed, &m_.extensionsRequired})
        list->erase(std::remove(list->begin(), list->end(), name), list->end());
    }
    // Fallback buffers (meshopt's uncompressed stand-ins, often without data) are now unused.
    for (tinygltf::Buffer& b : m_.buffers) b.extensions.erase(kMeshopt);
    if (m_.buffers[size_t(out_buffer_)].data.empty()) m_.buffers[size_t(out_buffer_)].data.push_back(0);
  }

 private:
  bool uses(const char* name) const {
    return std::find(m_.extensionsUsed.begin(), m_.extensionsUsed.end(), name) != m_.extensionsUsed.end() ||
           std::find(m_.extensionsRequired.begin(), m_.extensionsRequired.end(), name) !=
               m_.extensionsRequired.end();
  }

  // Room for `bytes` decoded bytes at the end of the output buffer, 4-aligned; returns the offset.
  std::size_t reserve(uint64_t bytes, const std::string& label) {
    if (bytes > budget_)
      fail(label + ": decoded size " + std::to_string(bytes) + " bytes is over the memory budget");
    budget_ -= bytes;
    std::vector<unsigned char>& data = m_.buffers[size_t(out_buffer_)].data;
    while (data.size() % 4) data.push_back(0);
    const std::size_t at = data.size();
    data.resize(at + bytes);
    return at;
  }

  unsigned char* out(std::size_t at) { return m_.buffers[size_t(out_buffer_)].data.data() + at; }

  // Bytes [offset, offset + length) of buffer `buffer`, checked.
  const unsigned char* source(uint64_t buffer, uint64_t offset, uint64_t length, const std::string& label) const {
    if (buffer >= m_.buffers.size()) fail(label + ": buffer " + std::to_string(buffer) + " does not exist");
    const std::vector<unsigned char>& data = m_.buffers[size_t(buffer)].data;
    if (!fits(offset, length, data.size()))
      fail(label + ": bytes " + std::to_string(offset) + " + " + std::to_string(length) + " run past buffer " +
           std::to_string(buffer) + " (" + std::to_string(data.size()) + " bytes)");
    return data.data() + offset;
  }

  void decode_view(std::size_t v) {
    if (skip_views_.count(int(v))) return;
    tinygltf::BufferView& view = m_.bufferViews[v];
    const auto it = view.extensions.find(kMeshopt);
    if (it == view.extensions.end()) return;
    const std::string label = "bufferView " + std::to_string(v) + " " + kMeshopt;
    const tinygltf::Value& ext = it->second;
    if (!ext.IsObject()) fail(label + " is not an object");
    const uint64_t buffer = member(ext, "buffer", label), offset = member(ext, "byteOffset", label, 0),
                   length = member(ext, "byteLength", label), stride = member(ext, "byteStride", label),
                   count = member(ext, "count", label);
    const std::string mode = text_member(ext, "mode", ""), filter = text_member(ext, "filter", "NONE");
    if (buffer == uint64_t(out_buffer_)) fail(label + ": buffer " + std::to_string(buffer) + " does not exist");
    const unsigned char* src = source(buffer, offset, length, label);
    if (count > (uint64_t(1) << 32) || stride == 0 || stride > 256)
      fail(label + ": count " + std::to_string(count) + " / byteStride " + std::to_string(stride) + " out of range");
    if (mode == "ATTRIBUTES" || mode == "TRIANGLES" || mode == "INDICES") {
      const uint64_t least = meshopt_min_length(mode, count, stride);
      if (length < least)
        fail(label + ": byteLength " + std::to_string(length) + " cannot hold " + std::to_string(count) +
             " elements of " + std::to_string(stride) + " bytes (" + mode + " needs at least " + std::to_string(least) +
             " bytes)");
    }
    const std::size_t at = reserve(count * stride, label);
    int rc = -1;
    if (mode == "ATTRIBUTES") {
      if (stride % 4 != 0) fail(label + ": ATTRIBUTES byteStride " + std::to_string(stride) + " is not a multiple of 4");
      rc = meshopt_decodeVertexBuffer(out(at), count, stride, src, length);
    } else if (mode == "TRIANGLES" || mode == "INDICES") {
      if (stride != 2 && stride != 4) fail(label + ": " + mode + " byteStride must be 2 or 4");
      if (mode == "TRIANGLES" && count % 3 != 0) fail(label + ": TRIANGLES count is not a multiple of 3");
      rc = mode == "TRIANGLES" ? meshopt_decodeIndexBuffer(out(at), count, stride, src, length)
                               : meshopt_decodeIndexSequence(out(at), count, stride, src, length);
    } else {
      fail(label + ": unknown mode '" + mode + "'");
    }
    if (rc != 0) fail(label + ": the compressed stream is malformed (meshopt error " + std::to_string(rc) + ")");
    if (filter == "OCTAHEDRAL") {
      if (mode != "ATTRIBUTES" || (stride != 4 && stride != 8)) fail(label + ": OCTAHEDRAL needs byteStride 4 or 8");
      meshopt_decodeFilterOct(out(at), count, stride);
    } else if (filter == "QUATERNION") {
      if (mode != "ATTRIBUTES" || stride != 8) fail(label + ": QUATERNION needs byteStride 8");
      meshopt_decodeFilterQuat(out(at), count, stride);
    } else if (filter == "EXPONENTIAL") {
      if (mode != "ATTRIBUTES") fail(label + ": EXPONENTIAL needs ATTRIBUTES mode");
      meshopt_decodeFilterExp(out(at), count, stride);
    } else if (filter != "NONE") {
      fail(label + ": unknown filter '" + filter + "'");
    }
    view.buffer = out_buffer_;
    view.byteOffset = at;
    view.byteLength = count * stride;
    view.extensions.erase(it);
  }

  // Writes draco attribute values (or indices) in the accessor's declared component type.
  template <class T>
  void put(const draco::PointAttribute& att, uint32_t points, int components, unsigned char* dst,
           const std::string& label) {
    std::vector<T> value(static_cast<size_t>(components));
    for (uint32_t p = 0; p < points; ++p) {
      if (!att.ConvertValue<T>(att.mapped_index(draco::PointIndex(p)), int8_t(components), value.data()))
        fail(label + ": value " + std::to_string(p) + " does not convert to the accessor's component type");
      std::memcpy(dst + size_t(p) * components * sizeof(T), value.data(), components * sizeof(T));
    }
  }

  // A stream attribute must be what the accessor of `semantic` declares: the same number of
  // components, floats for a float accessor and integers for an integer one, and, for the
  // semantics Draco names, the attribute of that kind (an id pointing at another attribute of the
  // stream, POSITION decoded from the texture coordinates, is refused here).
  static void check_draco_attribute(const draco::PointAttribute& att, const std::string& semantic,
                                    const tinygltf::Accessor& a, const std::string& label) {
    using draco::GeometryAttribute;
    const auto kind = att.attribute_type();
    auto kind_name = [](GeometryAttribute::Type t) -> std::string {
      switch (t) {
        case GeometryAttribute::POSITION: return "POSITION";
        case GeometryAttribute::NORMAL: return "NORMAL";
        case GeometryAttribute::COLOR: return "COLOR";
        case GeometryAttribute::TEX_COORD: return "TEX_COORD";
        case GeometryAttribute::GENERIC: return "GENERIC";
        default: return "type " + std::to_string(int(t));
      }
    };
    GeometryAttribute::Type expected = GeometryAttribute::GENERIC;
    if (semantic == "POSITION") expected = GeometryAttribute::POSITION;
    else if (semantic == "NORMAL") expected = GeometryAttribute::NORMAL;
    else if (semantic.rfind("TEXCOORD_", 0) == 0) expected = GeometryAttribute::TEX_COORD;
    else if (semantic.rfind("COLOR_", 0) == 0) expected = GeometryAttribute::COLOR;
    const bool named = expected != GeometryAttribute::GENERIC;
    // Other semantics: GENERIC, or the transcoder's own kinds (TANGENT, JOINTS, WEIGHTS).
    const bool kind_ok = named ? kind == expected
                               : kind != GeometryAttribute::POSITION && kind != GeometryAttribute::NORMAL &&
                                     kind != GeometryAttribute::COLOR && kind != GeometryAttribute::TEX_COORD;
    const int components = tinygltf::GetNumComponentsInType(uint32_t(a.type));
    const bool stream_float = att.data_type() == draco::DT_FLOAT32 || att.data_type() == draco::DT_FLOAT64;
    const bool accessor_float = a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT;
    const std::string what = "stream attribute " + std::to_string(att.unique_id()) + " (" + kind_name(kind) + ", " +
                             std::to_string(int(att.num_components())) + " " +
                             (stream_float ? "float" : "integer") + " components)";
    if (!kind_ok) fail(label + ": " + what + " is not a " + semantic + " attribute");
    if (int(att.num_components()) != components)
      fail(label + ": " + what + " does not match the accessor's " + std::to_string(components) + " components");
    if (stream_float != accessor_float)
      fail(label + ": " + what + " does not match the accessor's " + (accessor_float ? "float" : "integer") +
           " components");
  }

  int add_view(std::size_t at, uint64_t length, int target) {
    tinygltf::BufferView view;
    view.buffer = out_buffer_;
    view.byteOffset = at;
    view.byteLength = length;
    view.target = target;
    m_.bufferViews.push_back(std::move(view));
    return int(m_.bufferViews.size() - 1);
  }

  void decode_primitive(std::size_t mi, std::size_t pi) {
    if (metadata_only_ && metadata_only_->count({int(mi), int(pi)})) return;
    tinygltf::Primitive& prim = m_.meshes[mi].primitives[pi];
    const auto it = prim.extensions.find(kDraco);
    if (it == prim.extensions.end()) return;
    const std::string label = "mesh " + std::to_string(mi) + " primitive " + std::to_string(pi) + " " + kDraco;
    const tinygltf::Value& ext = it->second;
    if (!ext.IsObject() || !ext.Has("attributes") || !ext.Get("attributes").IsObject())
      fail(label + ": needs an object with 'bufferView' and 'attributes'");
    const uint64_t view_index = member(ext, "bufferView", label);
    if (view_index >= m_.bufferViews.size())
      fail(label + ": bufferView " + std::to_string(view_index) + " does not exist");
    const tinygltf::BufferView& view = m_.bufferViews[size_t(view_index)];
    const unsigned char* src =
        source(uint64_t(std::max(view.buffer, 0)), view.byteOffset, view.byteLength, label + " bufferView");
    if (view.buffer < 0) fail(label + ": bufferView " + std::to_string(view_index) + " has no buffer");

    // Bounded before libdraco sizes anything from the stream's own counts.
    const DracoCounts declared = DracoHeaderReader(src, view.byteLength).read();
    uint64_t draco_bytes = 0;
    if (declared.known) {
      if (declared.faces + declared.points > kDracoItemsPerByte * view.byteLength)
        fail(label + ": the stream declares " + std::to_string(declared.faces) + " faces and " +
             std::to_string(declared.points) + " points, more than its " + std::to_string(view.byteLength) +
             " bytes can hold");
      draco_bytes = declared.faces * kDracoBytesPerFace + declared.points * kDracoBytesPerPoint;
      if (draco_bytes > budget_)
        fail(label + ": decoding " + std::to_string(declared.faces) + " faces and " + std::to_string(declared.points) +
             " points takes about " + std::to_string(draco_bytes >> 20) + " MB, over the memory budget");
      budget_ -= draco_bytes;
    }
    draco::DecoderBuffer stream;
    stream.Init(reinterpret_cast<const char*>(src), view.byteLength);
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&stream);
    if (!decoded.ok()) fail(label + ": " + decoded.status().error_msg_string());
    const std::unique_ptr<draco::Mesh> mesh = std::move(decoded).value();
    const uint32_t points = mesh->num_points();
    const uint64_t corners = uint64_t(mesh->num_faces()) * 3;

    auto accessor_of = [&](int index, const std::string& what) -> tinygltf::Accessor& {
      if (index < 0 || size_t(index) >= m_.accessors.size())
        fail(label + ": " + what + " accessor " + std::to_string(index) + " does not exist");
      return m_.accessors[size_t(index)];
    };

    const tinygltf::Value::Object& attributes = ext.Get("attributes").Get<tinygltf::Value::Object>();
    std::set<int> ids;
    for (const auto& [name, id_value] : attributes) {
      const std::string alabel = label + " " + name;
      const auto attr = prim.attributes.find(name);
      if (attr == prim.attributes.end()) fail(alabel + ": the primitive has no such attribute");
      if (!id_value.IsInt() || id_value.Get<int>() < 0) fail(alabel + ": id is not a non-negative integer");
      const draco::PointAttribute* att = mesh->GetAttributeByUniqueId(uint32_t(id_value.Get<int>()));
      if (!att) fail(alabel + ": the stream has no attribute " + std::to_string(id_value.Get<int>()));
      tinygltf::Accessor& a = accessor_of(attr->second, name);
      if (!ids.insert(id_value.Get<int>()).second)
        fail(alabel + ": stream attribute " + std::to_string(id_value.Get<int>()) +
             " is already decoded into another attribute of the primitive");
      check_draco_attribute(*att, name, a, alabel);
      if (a.count != points)
        fail(alabel + ": accessor " + std::to_string(attr->second) + " count " + std::to_string(a.count) +
             " differs from the stream's " + std::to_string(points) + " points");
      const int components = tinygltf::GetNumComponentsInType(uint32_t(a.type));
      const int csize = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
      if (components < 1 || components > 4 || csize < 1) fail(alabel + ": accessor type is not a vertex attribute");
      const uint64_t bytes = uint64_t(points) * uint64_t(components * csize);
      const std::size_t at = reserve(bytes, alabel);
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_BYTE: put<int8_t>(*att, points, components, out(at), alabel); break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: put<uint8_t>(*att, points, components, out(at), alabel); break;
        case TINYGLTF_COMPONENT_TYPE_SHORT: put<int16_t>(*att, points, components, out(at), alabel); break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: put<uint16_t>(*att, points, components, out(at), alabel); break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: put<uint32_t>(*att, points, components, out(at), alabel); break;
        default: put<float>(*att, points, components, out(at), alabel); break;
      }
      a.bufferView = add_view(at, bytes, TINYGLTF_TARGET_ARRAY_BUFFER);
      a.byteOffset = 0;
      a.sparse = {};
    }

    if (prim.indices >= 0) {
      tinygltf::Accessor& a = accessor_of(prim.indices, "indices");
      if (a.count != corners)
        fail(label + ": indices accessor " + std::to_string(prim.indices) + " count " + std::to_string(a.count) +
             " differs from the stream's " + std::to_string(corners) + " corners");
      const int csize = tinygltf::GetComponentSizeInBytes(uint32_t(a.componentType));
      if (a.type != TINYGLTF_TYPE_SCALAR || (csize != 1 && csize != 2 && csize != 4) ||
          a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT)
        fail(label + ": indices accessor " + std::to_string(prim.indices) + " is not unsigned integer SCALAR");
      const std::size_t at = reserve(corners * uint64_t(csize), label + " indices");
      for (uint32_t f = 0; f < mesh->num_faces(); ++f)
        for (int k = 0; k < 3; ++k) {
          const uint32_t i = mesh->face(draco::FaceIndex(f))[k].value();
          if (csize < 4 && i >= (1u << (8 * csize)))
            fail(label + ": index " + std::to_string(i) + " does not fit the indices accessor's component type");
          std::memcpy(out(at) + (size_t(f) * 3 + size_t(k)) * size_t(csize), &i, size_t(csize));  // little-endian
        }
      a.bufferView = add_view(at, corners * uint64_t(csize), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
      a.byteOffset = 0;
      a.sparse = {};
    } else {
      // Without an indices accessor the primitive's triangles are its points in order: the
      // stream's faces must be exactly those, or the geometry would be scrambled.
      bool in_order = corners == points;
      for (uint32_t f = 0; in_order && f < mesh->num_faces(); ++f)
        for (int k = 0; k < 3; ++k)
          if (mesh->face(draco::FaceIndex(f))[k].value() != 3 * f + uint32_t(k)) in_order = false;
      if (!in_order)
        fail(label + ": the primitive has no indices accessor, but the stream's faces index its points (they cannot be "
                     "kept without one)");
    }
    prim.extensions.erase(it);
    stream_views_.insert(int(view_index));
    budget_ += draco_bytes;  // libdraco's mesh is freed on return
  }

  tinygltf::Model& m_;
  std::set<int> stream_views_;
  uint64_t& budget_;
  const std::set<std::pair<int, int>>* metadata_only_;
  std::set<int> skip_views_;
  int out_buffer_ = -1;
};

}  // namespace

std::vector<unsigned char> prepare_compressed(const unsigned char* data, std::size_t size, bool binary) {
  const unsigned char* json_begin = data;
  std::size_t json_size = size;
  if (binary) {
    uint32_t length = 0;
    std::memcpy(&length, data + 12, 4);
    json_begin = data + 20;
    json_size = length;
  }
  auto mentions = [&](const char* name) {
    const std::string_view text(reinterpret_cast<const char*>(json_begin), json_size);
    return text.find(name) != std::string_view::npos;
  };
  if (!mentions(kDraco) && !mentions(kMeshopt)) return {};
  nlohmann::json doc = nlohmann::json::parse(json_begin, json_begin + json_size, nullptr, false);
  if (!doc.is_object()) return {};  // the parser proper reports it
  bool changed = false;
  auto array = [&](const char* name) -> nlohmann::json* {
    auto it = doc.find(name);
    return it != doc.end() && it->is_array() ? &*it : nullptr;
  };
  nlohmann::json* accessors = array("accessors");
  if (nlohmann::json* meshes = array("meshes"))
    for (nlohmann::json& mesh : *meshes) {
      if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
      for (nlohmann::json& prim : mesh["primitives"]) {
        if (!prim.is_object() || !prim.contains("indices") || !prim["indices"].is_number_unsigned()) continue;
        const nlohmann::json* ext = prim.contains("extensions") && prim["extensions"].is_object() &&
                                            prim["extensions"].contains(kDraco)
                                        ? &prim["extensions"][kDraco]
                                        : nullptr;
        if (!ext || !ext->is_object() || !ext->contains("bufferView") || !(*ext)["bufferView"].is_number_unsigned())
          continue;
        const auto index = prim["indices"].get<uint64_t>();
        if (!accessors || index >= accessors->size() || !(*accessors)[index].is_object()) continue;
        nlohmann::json& accessor = (*accessors)[index];
        if (accessor.contains("bufferView")) continue;
        accessor["bufferView"] = (*ext)["bufferView"];
        changed = true;
      }
    }
  if (nlohmann::json* buffers = array("buffers"))
    for (std::size_t b = 0; b < buffers->size(); ++b) {
      nlohmann::json& buffer = (*buffers)[b];
      if (!buffer.is_object() || buffer.contains("uri") || (binary && b == 0)) continue;
      const auto ext = buffer.find("extensions");
      if (ext == buffer.end() || !ext->is_object() || !ext->contains(kMeshopt)) continue;
      buffer["uri"] = "data:application/octet-stream;base64,AA==";
      buffer["byteLength"] = 1;
      changed = true;
    }
  if (!changed) return {};
  std::string json = doc.dump();
  if (!binary) return {json.begin(), json.end()};
  while (json.size() % 4) json.push_back(' ');
  uint32_t length = 0, json_length = 0;
  std::memcpy(&length, data + 8, 4);
  std::memcpy(&json_length, data + 12, 4);
  const std::size_t rest = 20 + ((std::size_t(json_length) + 3) & ~std::size_t(3));  // the BIN chunk, if any
  std::vector<unsigned char> out(data, data + 20);
  out.insert(out.end(), json.begin(), json.end());
  if (rest < length) out.insert(out.end(), data + rest, data + length);
  const uint32_t new_length = uint32_t(out.size()), new_json_length = uint32_t(json.size());
  std::memcpy(out.data() + 8, &new_length, 4);
  std::memcpy(out.data() + 12, &new_json_length, 4);
  return out;
}

std::vector<int> decode_compressed(tinygltf::Model& model, uint64_t& budget_left,
                                   const std::set<std::pair<int, int>>* metadata_only) {
  Decoder decoder(model, budget_left, metadata_only);
  decoder.run();
  return decoder.stream_views();
}

}  // namespace pm
