// Writing the .glb/.gltf container (docs/format.md) and plain single-level glTFs: the writer's
// stages (write_internal.h) in order, then the document serialised into a temporary file, read
// back and renamed into place.
#include <bit>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>
#include <sys/stat.h>
#include <unistd.h>

#include "pm/container.h"
#include "pm/file_access.h"
#include "import_internal.h"
#include "write_internal.h"

namespace pm {
namespace {

namespace fs = std::filesystem;
using writer::fail;
using writer::Mode;
using writer::ends_with_glb;
static_assert(std::endian::native == std::endian::little, "the container's binary arrays are written as in memory");

// Custom image writer that keeps every image's uri as it is (the default one re-encodes decoded
// pixels and breaks on images it did not decode).
bool keep_image_uri(const std::string*, const std::string*, const tinygltf::Image*, bool, std::string*, void*) {
  return false;
}

// The source document, changed stage by stage into the output.
tinygltf::Model build_document(const writer::WriteInputs& in) {
  using namespace writer;
  check_inputs(in);
  OutputDocument doc{in.scene.source->model, {}};
  erase_extension(doc.model, kExtensionName);
  const WritePlan plan = plan_primitives(in);
  const Stripped stripped = strip_rewritten(doc.model, plan);
  const LodMeshes lod_mesh = add_lod_meshes(doc.model, plan);
  retire_replaced_accessors(doc.model, stripped.replaced);
  const bool stream = in.mode == Mode::kContainer && in.options.streamable;
  if (stream) {
    // The head, the base meshes, the animations, the splits, the finest level, the images
    // (docs/format.md, 3.0): a first frame needs only what precedes the animations.
    const Deferred later = rebuild_buffer(doc, *in.scene.source, true);
    const EncodedStream stream = encode_stream(in.result.domains);
    const int bases = add_view(doc, stream.bases.data(), stream.bases.size(), 0);
    append_views(doc, later.animations);
    const int splits = add_view(doc, stream.splits.data(), stream.splits.size(), 0);
    write_primitives(doc, plan, lod_mesh, in.mode);
    append_views(doc, later.images);
    place_images(doc, *in.scene.source, in.output_path);
    write_stream_extension(doc, in.result, stripped.removed_animations, bases, splits);
  } else {
    rebuild_buffer(doc, *in.scene.source);
    place_images(doc, *in.scene.source, in.output_path);
    write_primitives(doc, plan, lod_mesh, in.mode);
    if (in.mode == Mode::kContainer) write_extension(doc, in.result, stripped.removed_animations);
  }
  add_lod_nodes(doc.model, plan, lod_mesh);
  drop_unused_primitive_extensions(doc.model);
  drop_unused_quantization(doc.model);
  while (doc.bin.size() % 4) doc.bin.push_back(0);
  doc.model.buffers.clear();
  if (!doc.bin.empty()) {  // no data at all (a file passed through whole): no buffer, no empty BIN chunk
    tinygltf::Buffer buffer;
    buffer.data = std::move(doc.bin);
    doc.model.buffers = {std::move(buffer)};
  }
  return std::move(doc.model);
}

// What was written must load again with the reader the tools use, or it is not put in place: a
// file we cannot read back would fail every later step.
void check_reads_back(const std::string& file, bool container) {
  LoadOptions generous;
  generous.memory_budget = std::numeric_limits<std::size_t>::max() / 4;
  auto bytes = read_input_file(file, generous.memory_budget);
  if (!bytes) fail("cannot read the written file back (", bytes.error().message, ")");
  if (container) {
    auto back = importer::load_owned_container(std::move(*bytes), "the output", generous);
    if (!back) fail("the written container does not read back (", back.error().message, "); nothing written");
  } else {
    auto back = importer::load_owned_scene(std::move(*bytes), "the output", generous);
    if (!back) fail("the written file does not read back (", back.error().message, "); nothing written");
  }
}

// A .glb's bytes as tinygltf's writer lays them out (header, JSON chunk padded with spaces, BIN
// chunk padded with zeros), from the document's JSON and its one binary buffer.
void write_glb(std::ostream& out, const std::string& json, const std::vector<unsigned char>& bin) {
  auto word = [&](uint32_t v) { out.write(reinterpret_cast<const char*>(&v), 4); };
  const uint32_t json_pad = (4 - json.size() % 4) % 4, bin_pad = (4 - bin.size() % 4) % 4;
  const uint64_t length = 12 + 8 + json.size() + json_pad + (bin.empty() ? 0 : 8 + bin.size() + bin_pad);
  if (length > std::numeric_limits<uint32_t>::max()) fail("the output would be 4 GiB or more, over what a .glb holds");
  out.write("glTF", 4);
  word(2);
  word(uint32_t(length));
  word(uint32_t(json.size() + json_pad));
  word(0x4E4F534A);  // JSON
  out.write(json.data(), std::streamsize(json.size()));
  out.write("   ", json_pad);
  if (bin.empty()) return;
  word(uint32_t(bin.size() + bin_pad));
  word(0x004E4942);  // BIN
  out.write(reinterpret_cast<const char*>(bin.data()), std::streamsize(bin.size()));
  out.write("\0\0\0", bin_pad);
}

// The document serialised straight into `file`, and let go: no copy of the output is held beside
// it, and it is gone before the file is read back. A .glb's BIN chunk is written from the
// document's buffer itself (tinygltf's binary writer copies it first: the output's size again).
void serialise_to(tinygltf::Model model, const std::string& file, bool binary) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) fail(file, ": cannot open for writing");
  tinygltf::TinyGLTF gltf;
  gltf.SetImageWriter(keep_image_uri, nullptr);
  if (!binary) {
    if (!gltf.WriteGltfSceneToStream(&model, out, true, false)) fail("tinygltf could not serialise");
  } else {
    // The JSON with the first buffer empty, then its entry as the BIN chunk's: byteLength, no uri.
    std::vector<unsigned char> bin;
    const bool chunk = !model.buffers.empty() && model.buffers[0].uri.empty();
    if (chunk) bin.swap(model.buffers[0].data);
    std::ostringstream text;
    if (!gltf.WriteGltfSceneToStream(&model, text, false, false)) fail("tinygltf could not serialise");
    std::string json = std::move(text).str();
    if (chunk) {
      nlohmann::json doc = nlohmann::json::parse(json);
      nlohmann::json& entry = doc.at("buffers").at(0);
      entry.erase("uri");
      entry["byteLength"] = bin.size();
      json = doc.dump();
    }
    model = tinygltf::Model();
    write_glb(out, json, bin);
  }
  out.flush();
  if (!out) fail(file, ": write failed (disk full?)");
}

// The document written to a temporary file beside `path`, read back, then renamed over `path`:
// a failure at any step leaves `path` as it was.
void write_atomically(const writer::WriteInputs& in, const std::string& path, bool binary, bool container) {
  std::string tmp = path + ".tmp-XXXXXX";
  int fd = mkstemp(tmp.data());
  if (fd < 0) fail("cannot create a temporary file beside it: ", std::strerror(errno));
  close(fd);
  try {
    serialise_to(build_document(in), tmp, binary);
    check_reads_back(tmp, container);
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

Expected<bool> write_document(const Scene& scene, const BuildResult& result, Mode mode,
                              const std::vector<std::size_t>& levels, const WriteOptions& options,
                              const std::string& path) {
  try {
    write_atomically({scene, result, mode, levels, options, path}, path, ends_with_glb(path), mode == Mode::kContainer);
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
  return write_document(scene, result, Mode::kContainer, {}, options, path);
}

Expected<bool> write_single_level(const Scene& scene, const BuildResult& result,
                                  const std::vector<std::size_t>& levels, const std::string& path) {
  return write_document(scene, result, Mode::kSingleLevel, levels, {}, path);
}

}  // namespace pm
