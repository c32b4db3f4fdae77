// The glTF cameras of a scene, as a viewer needs them: the node that carries each and its
// projection. Read from the scene's source document (like scene_materials), so the importer and
// pm::Scene stay as they are.
#pragma once
#include <string>
#include <vector>

#include "pm/scene.h"

namespace pm {

struct SceneCamera {
  std::string name;       // the camera's name, else the node's
  int node = -1;          // Scene::nodes index: the camera looks down the node's -Z, +Y up
  bool perspective = true;
  float yfov = 0.8f;      // perspective: vertical field of view, radians
  float aspect = 0.0f;    // perspective: the file's aspect ratio, 0 when it gives none
  float ymag = 1.0f;      // orthographic: half the view's height
  float znear = 0.01f, zfar = 0.0f;  // zfar 0: infinite (perspective without one)
};

// One entry per node that references a camera, in node order; empty without a source document.
std::vector<SceneCamera> scene_cameras(const Scene& scene);

}  // namespace pm
