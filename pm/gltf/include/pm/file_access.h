// Every file the tools read because a user or a document named it goes through here: the input
// itself, the external buffers and images a .gltf names, and pmbuild's batch manifest
// (docs/hardening.md).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "pm/error.h"

namespace pm {

// The deepest nesting of arrays/objects that any JSON the tools read may have (a glTF document,
// pmbuild's batch manifest); deeper is refused with json_too_deep_message().
constexpr int kMaxJsonDepth = 128;
inline std::string json_too_deep_message() {
  return "JSON nests arrays/objects deeper than " + std::to_string(kMaxJsonDepth) + " levels";
}

// Reads the regular file at `path` whole when it holds at most `max_bytes`. Directories, FIFOs,
// sockets and devices are refused without blocking on them; the size is checked before reading.
Expected<std::vector<unsigned char>> read_input_file(const std::string& path, std::uint64_t max_bytes);

// The folder a document's external URIs are resolved in.
class InputFolder {
 public:
  // `folder` empty: in-memory input, which has no folder (every external file is refused).
  explicit InputFolder(const std::string& folder);

  // The path a glTF uri names, or a Failure saying why it is refused: the uri is percent-decoded,
  // must be relative, and must stay inside the folder once '..' and symlinks are resolved (real
  // paths compared). `missing_ok`: a file that does not exist gives "" instead of a Failure.
  std::string resolve(const std::string& uri, bool missing_ok = false) const;

  // Reads `bytes` bytes (the count the document declares; the file may be longer) of the regular
  // file `path` (from resolve()); Failure when it is not a regular file or is shorter.
  static std::vector<unsigned char> read_prefix(const std::string& path, std::uint64_t bytes);

  // The real path of `path` (a path on disk, not a uri, e.g. an entry of the folder) when, with
  // symlinks and '..' resolved, it lies inside the folder and is a regular file; nothing is opened
  // (a FIFO cannot block). Else a Failure saying why: "is a symlink leading outside the folder
  // F", "is a symlink that cannot be resolved (...)", "is a FIFO (named pipe), not a regular file".
  // read_input_file() still checks what it opens.
  std::string regular_file_inside(const std::string& path) const;

 private:
  std::string folder_;  // real path, "" = none
};

// A glTF uri percent-decoded as tinygltf decodes it ('+' is a space), refusing a '%' not followed
// by two hex digits and a decoded NUL.
std::string decode_uri(const std::string& uri);

}  // namespace pm
