// Internal: what stands between an untrusted glTF document and tinygltf. The JSON is read once,
// by nlohmann's SAX parser, building no document (its messages are the ones reported), with a nesting-depth limit (tinygltf's JSON-to-Value
// conversion recurses and would overflow the stack), checked for what tinygltf reads wrongly
// (negative offsets read as 0) or refuses unclearly (glTF 1.0, unsupported extensionsRequired),
// and every external file it names is resolved inside the input's folder and charged against the
// memory budget before tinygltf may read it, through the callbacks given here.
#pragma once
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <tiny_gltf.h>

#include "pm/file_access.h"

namespace pm {

class DocumentGate {
 public:
  // `json`: the JSON text (a .gltf or a GLB's JSON chunk). `base_dir`: the folder passed to
  // tinygltf ("" = in-memory input, no external file). `budget`: bytes external files may take.
  // `refuse_gltf1`: a .gltf, whose glTF 1.0 (asset.version "1.x", or dictionaries where 2.0 has
  // arrays) is said as such (a GLB's version is in its header). Throws Failure naming the problem.
  DocumentGate(const unsigned char* json, std::size_t size, const std::string& base_dir, uint64_t budget,
               bool refuse_gltf1);
  DocumentGate(const DocumentGate&) = delete;
  DocumentGate& operator=(const DocumentGate&) = delete;

  // File-system callbacks for tinygltf: only the files approved here exist, and each reads
  // only its declared bytes.
  tinygltf::FsCallbacks callbacks();
  // The first refusal met while tinygltf read a file ("" = none): the cause worth reporting.
  const std::string& read_error() const { return read_error_; }

 private:
  struct Approved {
    std::string label;  // "buffer 1 uri 'a.bin'"
    std::string path;   // real path inside the folder
    bool image = false;
    uint64_t bytes = 0;  // buffers: declared byteLength
  };
  static bool exists(const std::string& path, void* self);
  static std::string expand(const std::string& path, void*) { return path; }
  static bool read(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* self);
  static bool write(std::string*, const std::string&, const std::vector<unsigned char>&, void*) { return false; }

  std::map<std::string, Approved> approved_;  // keyed by the path tinygltf asks for
  uint64_t budget_left_;
  std::string read_error_;
};

}  // namespace pm
