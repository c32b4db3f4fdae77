// The output's one buffer. Every source buffer view is copied into it at its own index, keeping
// its offset modulo 4 so accessor alignment inside it is unchanged (a view only stand-ins and
// decoded compressed streams used keeps its slot with 4 zero bytes); images are placed (embedded
// or their URI rewritten); and new views are appended, each 4-byte aligned.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "pm/file_access.h"
#include "write_internal.h"

namespace pm::writer {
namespace {

namespace fs = std::filesystem;

// Per view, whether a kept accessor or image uses it (`live`), and whether a source accessor or
// a decoded compressed stream did (`retired`).
struct ViewUse {
  std::vector<char> live, retired;
};

ViewUse view_use(const tinygltf::Model& m, const SourceDocument& source) {
  const std::size_t n = m.bufferViews.size();
  ViewUse use{std::vector<char>(n, 0), std::vector<char>(n, 0)};
  auto mark = [&](std::vector<char>& set, int v) {
    if (v >= 0 && std::size_t(v) < n) set[v] = 1;
  };
  auto mark_accessor = [&](std::vector<char>& set, const tinygltf::Accessor& a) {
    mark(set, a.bufferView);
    if (a.sparse.isSparse) {
      mark(set, a.sparse.indices.bufferView);
      mark(set, a.sparse.values.bufferView);
    }
  };
  for (auto& a : m.accessors) mark_accessor(use.live, a);
  for (auto& image : m.images) mark(use.live, image.bufferView);
  for (const tinygltf::Accessor& a : source.model.accessors) mark_accessor(use.retired, a);
  for (int v : source.decoded_views) mark(use.retired, v);
  return use;
}

std::string sniff_mime(const std::vector<unsigned char>& b) {
  if (b.size() >= 4 && b[0] == 0x89 && b[1] == 'P' && b[2] == 'N' && b[3] == 'G') return "image/png";
  if (b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return "image/jpeg";
  if (b.size() >= 12 && std::memcmp(b.data() + 8, "WEBP", 4) == 0) return "image/webp";
  if (b.size() >= 12 && std::memcmp(b.data() + 1, "KTX 20", 6) == 0) return "image/ktx2";
  return "";
}

std::string percent_encode(const std::string& path) {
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

}  // namespace

bool ends_with_glb(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext == ".glb";
}

Deferred rebuild_buffer(OutputDocument& doc, const SourceDocument& source, bool stream_order) {
  tinygltf::Model& m = doc.model;
  std::vector<unsigned char>& bin = doc.bin;
  const ViewUse use = view_use(m, source);
  // For the stream's order, the views only images use and those only animations use are left
  // for append_views: 1 image, 2 animation, 3 anything else too.
  const std::size_t n = m.bufferViews.size();
  std::vector<uint8_t> users(n, 0);
  if (stream_order) {
    std::vector<char> animated(m.accessors.size(), 0);
    for (const tinygltf::Animation& a : m.animations)
      for (const tinygltf::AnimationSampler& s : a.samplers)
        for (int acc : {s.input, s.output})
          if (acc >= 0 && std::size_t(acc) < animated.size()) animated[acc] = 1;
    auto mark = [&](int v, uint8_t who) {
      if (v >= 0 && std::size_t(v) < n) users[v] |= who;
    };
    for (const tinygltf::Image& image : m.images) mark(image.bufferView, 1);
    for (std::size_t i = 0; i < m.accessors.size(); ++i) {
      const tinygltf::Accessor& a = m.accessors[i];
      const uint8_t who = animated[i] ? 2 : 4;
      mark(a.bufferView, who);
      if (a.sparse.isSparse) {
        mark(a.sparse.indices.bufferView, who);
        mark(a.sparse.values.bufferView, who);
      }
    }
  }
  Deferred deferred;
  for (std::size_t v = 0; v < n; ++v) {
    tinygltf::BufferView& view = m.bufferViews[v];
    if (users[v] == 1 || users[v] == 2) {
      (users[v] == 1 ? deferred.images : deferred.animations).push_back(int(v));
      continue;
    }
    if (!use.live[v] && use.retired[v]) {  // nothing but what this writer replaced used it
      while (bin.size() % 4) bin.push_back(0);
      view.buffer = 0;
      view.byteOffset = bin.size();
      view.byteLength = 4;
      view.byteStride = 0;
      view.target = 0;
      bin.insert(bin.end(), 4, 0);
      continue;
    }
    if (view.buffer < 0 || std::size_t(view.buffer) >= m.buffers.size())
      fail("bufferViews[", v, "]: buffer ", view.buffer, " out of range");
    const auto& data = m.buffers[view.buffer].data;
    if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset)
      fail("bufferViews[", v, "]: bytes [", view.byteOffset, ", ", view.byteOffset + view.byteLength,
           ") past the end of buffer ", view.buffer, " (", data.size(), " bytes)");
    while (bin.size() % 4 != view.byteOffset % 4) bin.push_back(0);
    std::size_t offset = bin.size();
    bin.insert(bin.end(), data.begin() + view.byteOffset, data.begin() + view.byteOffset + view.byteLength);
    view.buffer = 0;
    view.byteOffset = offset;
  }
  return deferred;
}

void append_views(OutputDocument& doc, const std::vector<int>& views) {
  for (int v : views) {
    tinygltf::BufferView& view = doc.model.bufferViews[std::size_t(v)];
    if (view.buffer < 0 || std::size_t(view.buffer) >= doc.model.buffers.size())
      fail("bufferViews[", v, "]: buffer ", view.buffer, " out of range");
    const auto& data = doc.model.buffers[view.buffer].data;
    if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset)
      fail("bufferViews[", v, "]: bytes past the end of buffer ", view.buffer);
    while (doc.bin.size() % 4 != view.byteOffset % 4) doc.bin.push_back(0);
    const std::size_t offset = doc.bin.size();
    doc.bin.insert(doc.bin.end(), data.begin() + std::ptrdiff_t(view.byteOffset),
                   data.begin() + std::ptrdiff_t(view.byteOffset + view.byteLength));
    view.buffer = 0;
    view.byteOffset = offset;
  }
}

// Embedded images stay embedded (a data URI becomes a bufferView); an external one is embedded
// into a .glb output, or its URI rewritten relative to a .gltf output's folder.
void place_images(OutputDocument& doc, const SourceDocument& source, const std::string& output_path) {
  const bool glb = ends_with_glb(output_path);
  for (tinygltf::Image& image : doc.model.images) {
    if (image.bufferView >= 0) continue;
    const bool external = !image.uri.empty();
    if (external && image.uri.find(':') != std::string::npos) continue;  // an absolute URL stays
    std::string mime = image.mimeType.empty() ? sniff_mime(image.image) : image.mimeType;
    if ((!external || glb) && !image.image.empty() && !mime.empty()) {
      image.bufferView = add_view(doc, image.image.data(), image.image.size(), 0);
      image.mimeType = mime;
      image.uri.clear();
    } else if (external && !source.base_dir.empty()) {
      const fs::path target = fs::absolute(fs::path(source.base_dir) / decode_uri(image.uri));  // as the reader found it
      const fs::path folder = fs::absolute(fs::path(output_path)).parent_path();
      image.uri = percent_encode(target.lexically_normal().lexically_relative(folder.lexically_normal()).generic_string());
    }
    image.image.clear();
  }
}

int add_view(OutputDocument& doc, const void* bytes, std::size_t size, int target) {
  while (doc.bin.size() % 4) doc.bin.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = doc.bin.size();
  view.byteLength = size;
  view.target = target;
  const auto* p = static_cast<const unsigned char*>(bytes);
  doc.bin.insert(doc.bin.end(), p, p + size);
  doc.model.bufferViews.push_back(std::move(view));
  return int(doc.model.bufferViews.size() - 1);
}

}  // namespace pm::writer
