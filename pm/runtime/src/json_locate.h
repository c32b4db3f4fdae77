// Just enough JSON for the streaming reader: the GLB's JSON is checked to be well formed (depth
// limited), then walked to extensions.SKELPM_progressive_mesh.{version, stream} and that
// bufferView's byteOffset/byteLength; every other value is skipped, nothing is built.
#pragma once
#include <cstdint>
#include <string>
#include <string_view>

namespace pm::detail {

// The stream's two parts (header and base meshes; splits) within the BIN chunk's data; the
// animations lie between them.
struct StreamLocation {
  uint64_t offset[2] = {0, 0}, length[2] = {0, 0};
};

// Throws Failure naming what is missing or malformed.
StreamLocation locate_stream(std::string_view json);

}  // namespace pm::detail
