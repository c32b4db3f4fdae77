// Internal: compressed geometry (KHR_draco_mesh_compression, EXT_meshopt_compression) decoded in
// place, so the importer and the container writer only ever see plain accessors.
#pragma once
#include <cstddef>
#include <cstdint>
#include <set>
#include <utility>
#include <vector>

#include <tiny_gltf.h>

namespace pm {

// tinygltf refuses two valid forms these extensions use: a Draco primitive's indices accessor
// without a bufferView, and a meshopt fallback buffer without data. Returns the document (GLB
// or JSON, as given) with stand-ins for both (the Draco view as the accessor's bufferView, one
// zero byte as the buffer), or an empty vector when it needs none. decode_compressed() then
// replaces every stand-in. `data` is a GLB whose framing was checked, or JSON.
std::vector<unsigned char> prepare_compressed(const unsigned char* data, std::size_t size, bool binary);

// Decodes every EXT_meshopt_compression bufferView and every KHR_draco_mesh_compression primitive
// of `model` into one appended buffer, and removes both extensions from the document. No object
// is renumbered: a decoded bufferView keeps its index (now pointing at the decoded bytes), a Draco
// primitive's accessors keep theirs (each gets an appended bufferView). The decoded bytes are
// charged against `budget_left`; a malformed stream throws Failure naming the object. Returns the
// bufferViews that held the Draco streams (unused now). `metadata_only` (load_scene_head; null
// otherwise): those (mesh, primitive) pairs are not decoded, nor the meshopt bufferViews their
// accessors use (their bytes have not arrived; nothing reads them).
std::vector<int> decode_compressed(tinygltf::Model& model, uint64_t& budget_left,
                                   const std::set<std::pair<int, int>>* metadata_only = nullptr);

}  // namespace pm
