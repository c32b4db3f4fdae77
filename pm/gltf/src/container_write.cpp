// Writing the .glb/.gltf container (docs/format.md) and plain single-level glTFs: the writer's
// stages (write_internal.h) in order, then the document serialised, read back and written
// atomically.
#include <bit>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <sys/stat.h>
#include <unistd.h>

#include "pm/container.h"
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

// The document as the file's bytes. The caller lets the model go before the bytes are read
// back, so that one copy of the output's buffers is held beside them, not two.
std::string serialise(tinygltf::Model model, bool binary) {
  std::ostringstream serialised;
  tinygltf::TinyGLTF gltf;
  gltf.SetImageWriter(keep_image_uri, nullptr);
  if (!gltf.WriteGltfSceneToStream(&model, serialised, !binary, binary)) fail("tinygltf could not serialise");
  return std::move(serialised).str();
}

// Checks the bytes read back, writes them to a temporary file beside `path`, then renames it
// over `path`.
void write_atomically(const std::string& bytes, const std::string& path, bool container) {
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

Expected<bool> write_document(const Scene& scene, const BuildResult& result, Mode mode,
                              const std::vector<std::size_t>& levels, const WriteOptions& options,
                              const std::string& path) {
  try {
    // Two statements: the model (a by-value argument) is gone at the end of the first.
    const std::string bytes = serialise(build_document({scene, result, mode, levels, options, path}), ends_with_glb(path));
    write_atomically(bytes, path, mode == Mode::kContainer);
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
