// Internal: the parsed glTF document behind a Scene, shared by import and the container writer.
#pragma once
#include <string>

#include <tiny_gltf.h>

#include "pm/scene.h"

namespace pm {

struct SourceDocument {
  tinygltf::Model model;
  std::string path;  // as given to load_scene (or the name given with the memory buffer)
};

}  // namespace pm
