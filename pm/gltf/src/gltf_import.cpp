// glTF 2.0 -> Scene: the file's framing checked, the document parsed by tinygltf behind the
// DocumentGate, compressed geometry decoded, then the importer's stages (import_internal.h) in
// order. tinygltf checks the document's structure but not its ranges: the stages check every
// index, offset, stride and count before it is used, the input being untrusted.
#include "pm/gltf_import.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <new>
#include <sstream>

#include "decode.h"
#include "document_gate.h"
#include "import_internal.h"
#include "pm/file_access.h"
#include "source_document.h"

namespace pm {
namespace {

using importer::fail;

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

// The importer's stages in order (extensionsRequired: checked by DocumentGate before tinygltf
// parsed the file).
Scene import_model(const tinygltf::Model& model, uint64_t budget, const std::set<std::pair<int, int>>* metadata_only) {
  importer::ImportContext ctx{model, budget, metadata_only};
  importer::check_references(model);
  Scene scene;
  importer::import_nodes(model, scene);
  importer::check_rest_transforms(scene);
  importer::import_roots(model, scene);
  importer::import_skins(ctx, scene);
  importer::import_primitives(ctx, scene);
  importer::import_clips(ctx, scene);
  importer::check_unread_accessors(model);
  return scene;
}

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

// The document tinygltf parsed, with its warnings and errors (kept as the scene's warnings).
struct ParsedDocument {
  std::shared_ptr<SourceDocument> doc;
  std::string err, warn;
  std::size_t size = 0;  // the bytes parsed: the file's, or those of the copy prepare_compressed made
};

// The file's framing checked, then the document parsed by tinygltf behind a DocumentGate.
ParsedDocument parse(const unsigned char* data, std::size_t size, const std::string& name,
                     const std::string& base_dir, const LoadOptions& options) {
  ParsedDocument out;
  out.doc = std::make_shared<SourceDocument>();
  SourceDocument& doc = *out.doc;
  doc.path = name;
  doc.base_dir = base_dir;  // "" for input from memory: no external file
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
  const std::vector<unsigned char> prepared = prepare_compressed(data, size, binary);
  if (!prepared.empty()) {
    data = prepared.data();
    size = prepared.size();
  }
  const bool ok = binary ? loader.LoadBinaryFromMemory(&doc.model, &out.err, &out.warn, data, unsigned(size), base_dir)
                         : loader.LoadASCIIFromString(&doc.model, &out.err, &out.warn,
                                                      reinterpret_cast<const char*>(data), unsigned(size), base_dir);
  if (!ok) {
    if (!gate.read_error().empty()) fail(gate.read_error());
    std::string message;
    for (const std::string& line : lines(out.err)) message += (message.empty() ? "" : "; ") + line;
    fail(message.empty() ? "not a readable glTF document" : message);
  }
  if (doc.model.asset.version.rfind("1", 0) == 0) fail("glTF 1.0 is not supported (only glTF 2.0 is read)");
  out.size = size;
  return out;
}

}  // namespace

Expected<Scene> importer::load_document(const unsigned char* data, std::size_t size, const std::string& name,
                                        const std::string& base_dir, const LoadOptions& options,
                                        const std::set<std::pair<int, int>>* metadata_only,
                                        const std::function<void()>& release) {
  try {
    if (size == 0) fail("empty file");
    if (size > options.memory_budget) fail("file size " + std::to_string(size) + " is over the memory budget");
    if (size > std::numeric_limits<uint32_t>::max()) fail("files of 4 GiB or more are not supported");
    ParsedDocument parsed = parse(data, size, name, base_dir, options);
    if (release) release();  // data is not read past here
    SourceDocument& doc = *parsed.doc;
    // The document is held whole (the container writer copies it): charge its buffers.
    uint64_t held = parsed.size;
    for (const tinygltf::Buffer& b : doc.model.buffers) held += b.data.size();
    if (held > options.memory_budget) fail("buffers are over the memory budget");
    uint64_t budget_left = options.memory_budget - held;
    doc.decoded_views = decode_compressed(doc.model, budget_left, metadata_only);
    Scene scene = import_model(doc.model, budget_left, metadata_only);
    for (std::string& line : lines(parsed.warn)) scene.warnings.push_back(std::move(line));
    for (std::string& line : lines(parsed.err)) scene.warnings.push_back(std::move(line));
    scene.source = std::move(parsed.doc);
    return scene;
  } catch (const std::bad_alloc&) {
    return Error{name + ": out of memory"};
  } catch (const std::exception& e) {
    return Error{name + ": " + e.what()};
  }
}

Expected<Scene> load_scene(const std::string& path, const LoadOptions& options) {
  auto bytes = read_input_file(path, options.memory_budget);
  if (!bytes) return bytes.error();
  const std::string dir = std::filesystem::path(path).parent_path().string();
  return importer::load_document(bytes->data(), bytes->size(), path, dir.empty() ? "." : dir, options, nullptr,
                                 [&] { std::vector<unsigned char>().swap(*bytes); });
}

Expected<Scene> load_scene_from_memory(const void* data, std::size_t size, const std::string& name,
                                       const LoadOptions& options) {
  return importer::load_document(static_cast<const unsigned char*>(data), size, name, "", options, nullptr);
}

Expected<Scene> importer::load_owned_scene(std::vector<unsigned char> bytes, const std::string& name,
                                           const LoadOptions& options) {
  return load_document(bytes.data(), bytes.size(), name, "", options, nullptr,
                       [&] { std::vector<unsigned char>().swap(bytes); });
}

}  // namespace pm
