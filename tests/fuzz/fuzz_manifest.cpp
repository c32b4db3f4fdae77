// libFuzzer target: pmbuild's batch manifest reader (pmbuild::parse_manifest, pm/tools/batch.h) on
// arbitrary bytes, as a planted or damaged out/pmbuild-manifest.json gives it. Every input must
// come back as a Manifest or a one-line error without a library exception's text; a Manifest
// must survive its own writer: manifest_text() parses back to the same entries.
#include <cstddef>
#include <cstdint>
#include <string>

#include "batch.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  pmbuild::Manifest manifest;
  std::string error;
  if (!pmbuild::parse_manifest(data, size, &manifest, &error)) {
    // The warning must say something, on one line, in our words (a parse error may quote the
    // input's bytes, so only its start is the library's).
    if (error.empty() || error.find('\n') != std::string::npos || error.rfind("[json.exception", 0) == 0)
      __builtin_trap();
    if (!manifest.empty()) __builtin_trap();  // a damaged manifest yields nothing
    return 0;
  }
  const std::string text = pmbuild::manifest_text(manifest);  // parsed strings are UTF-8: no throw
  pmbuild::Manifest again;
  std::string again_error;
  if (!pmbuild::parse_manifest(reinterpret_cast<const unsigned char*>(text.data()), text.size(), &again, &again_error) ||
      again != manifest)
    __builtin_trap();
  return 0;
}
