// Internal: the parsed glTF document behind a Scene, shared by import and the container writer.
#pragma once
#include <string>
#include <vector>

#include <tiny_gltf.h>

#include "pm/scene.h"

namespace pm {

struct SourceDocument {
  tinygltf::Model model;
  std::string path;      // as given to load_scene (or the name given with the memory buffer)
  std::string base_dir;  // folder relative URIs resolve against; empty for in-memory input
  // bufferViews that held compressed streams (Draco) now decoded: nothing reads them any more.
  std::vector<int> decoded_views;
};

}  // namespace pm
