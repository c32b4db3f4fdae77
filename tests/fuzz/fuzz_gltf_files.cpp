// libFuzzer target: a .gltf document with external URIs, loaded from a sandbox folder by path (the
// tools' load path). The sandbox holds files a document may name (a.bin, sub/b.bin, a symlink to
// a.bin) and ones it must not read: a symlink and a sibling file outside the folder holding a
// marker, a FIFO (reading it would block), a folder. A loaded Scene must never hold the marker.
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "pm/gltf_import.h"
#include "source_document.h"

namespace {

namespace fs = std::filesystem;

const std::string kMarker = "SKELPM-FUZZ-OUTSIDE-THE-SANDBOX";

std::string make_sandbox() {
  const fs::path root = fs::temp_directory_path() / ("skelpm_fuzz_sandbox_" + std::to_string(getpid()));
  fs::remove_all(root);
  fs::create_directories(root / "in" / "sub");
  fs::create_directories(root / "in" / "dir");
  std::string outside;
  while (outside.size() < 4096) outside += kMarker;
  std::ofstream(root / "secret.bin", std::ios::binary) << outside;
  std::string inside(4096, '\0');
  for (std::size_t i = 0; i < inside.size(); ++i) inside[i] = char(i * 7);
  std::ofstream(root / "in" / "a.bin", std::ios::binary) << inside;
  std::ofstream(root / "in" / "sub" / "b.bin", std::ios::binary) << inside;
  fs::create_symlink("a.bin", root / "in" / "link_in.bin");
  fs::create_symlink("../secret.bin", root / "in" / "link_out.bin");
  mkfifo((root / "in" / "pipe.bin").c_str(), 0600);
  return (root / "in").string();
}

bool holds_marker(const std::vector<unsigned char>& bytes) {
  return std::search(bytes.begin(), bytes.end(), kMarker.begin(), kMarker.end()) != bytes.end();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string sandbox = make_sandbox();
  const std::string path = sandbox + "/doc.gltf";
  std::ofstream(path, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data), std::streamsize(size));
  pm::LoadOptions options;
  options.memory_budget = std::size_t(64) << 20;
  auto scene = pm::load_scene(path, options);
  if (!scene) {
    if (scene.error().message.empty()) __builtin_trap();  // errors must say something
    return 0;
  }
  for (const auto& buffer : scene->source->model.buffers)
    if (holds_marker(buffer.data)) __builtin_trap();  // read a file outside the input's folder
  for (const auto& image : scene->source->model.images)
    if (holds_marker(image.image)) __builtin_trap();
  return 0;
}
