// Nodes: each one's mesh, skin, morph weights and transform, checked; the hierarchy (one parent
// each, no cycle); the roots of the scene that is drawn; and the rest pose checked to stay finite.
#include <algorithm>
#include <cmath>

#include <glm/gtc/type_ptr.hpp>

#include "import_internal.h"
#include "pm/skeleton.h"

namespace pm::importer {
namespace {

// Finite as double is not enough: the Scene holds floats (1e300 becomes inf).
void check_finite(const std::vector<double>& values, const std::string& what) {
  for (double v : values)
    if (!std::isfinite(v)) fail(what + " has a non-finite value");
    else if (!std::isfinite(float(v))) fail(what + " has a value too large for a float (" + num(v) + ")");
}

void read_transform(const tinygltf::Node& src, const std::string& label, Node& node) {
  if (!src.matrix.empty()) {
    if (src.matrix.size() != 16) fail(label + ": matrix has " + std::to_string(src.matrix.size()) + " values");
    check_finite(src.matrix, label + " matrix");
    node.has_matrix = true;
    float m[16];
    std::copy(src.matrix.begin(), src.matrix.end(), m);
    node.matrix = glm::make_mat4(m);  // both column-major
  }
  if (!src.translation.empty()) {
    if (src.translation.size() != 3) fail(label + ": translation needs 3 values");
    check_finite(src.translation, label + " translation");
    node.translation = glm::vec3(src.translation[0], src.translation[1], src.translation[2]);
  }
  if (!src.scale.empty()) {
    if (src.scale.size() != 3) fail(label + ": scale needs 3 values");
    check_finite(src.scale, label + " scale");
    node.scale = glm::vec3(src.scale[0], src.scale[1], src.scale[2]);
  }
  if (!src.rotation.empty()) {
    if (src.rotation.size() != 4) fail(label + ": rotation needs 4 values");
    check_finite(src.rotation, label + " rotation");
    const glm::quat q(float(src.rotation[3]), float(src.rotation[0]), float(src.rotation[1]), float(src.rotation[2]));
    if (!(glm::length(q) > 1e-6f)) fail(label + ": rotation is not a unit quaternion");
    node.rotation = glm::normalize(q);  // exporters round to a few digits
  }
}

// Node i's own fields (not its children).
void read_node(const tinygltf::Model& m, std::size_t i, Node& node) {
  const tinygltf::Node& src = m.nodes[i];
  const std::string label = "node " + std::to_string(i);
  node.name = src.name;
  if (src.mesh < -1 || src.mesh >= int(m.meshes.size()))
    fail(label + ": mesh " + std::to_string(src.mesh) + " does not exist");
  if (src.skin < -1 || src.skin >= int(m.skins.size()))
    fail(label + ": skin " + std::to_string(src.skin) + " does not exist");
  node.mesh = src.mesh;
  node.skin = src.skin;
  const std::vector<double>& weights =
      !src.weights.empty() || src.mesh < 0 ? src.weights : m.meshes[size_t(src.mesh)].weights;
  check_finite(weights, label + " weights");
  node.weights.assign(weights.begin(), weights.end());
  read_transform(src, label, node);
}

void link_children(const tinygltf::Model& m, std::size_t i, Scene& scene) {
  const std::string label = "node " + std::to_string(i);
  for (int child : m.nodes[i].children) {
    if (child < 0 || size_t(child) >= scene.nodes.size())
      fail(label + ": child " + std::to_string(child) + " does not exist");
    if (size_t(child) == i) fail(label + " is its own child");
    if (scene.nodes[size_t(child)].parent >= 0)
      fail("node " + std::to_string(child) + " has two parents (" + std::to_string(scene.nodes[size_t(child)].parent) +
           " and " + std::to_string(i) + ")");
    scene.nodes[size_t(child)].parent = int(i);
    scene.nodes[i].children.push_back(child);
  }
}

// With one parent each, a node that no parentless node reaches lies on a cycle.
void check_acyclic(const Scene& scene) {
  const size_t n = scene.nodes.size();
  std::vector<char> reached(n, 0);
  std::vector<int> stack;
  for (size_t i = 0; i < n; ++i)
    if (scene.nodes[i].parent < 0) stack.push_back(int(i));
  while (!stack.empty()) {
    const int v = stack.back();
    stack.pop_back();
    reached[size_t(v)] = 1;
    for (int c : scene.nodes[size_t(v)].children) stack.push_back(c);
  }
  for (size_t i = 0; i < n; ++i)
    if (!reached[i]) fail("node " + std::to_string(i) + " is part of a cycle in the node hierarchy");
}

}  // namespace

void import_nodes(const tinygltf::Model& m, Scene& scene) {
  scene.nodes.resize(m.nodes.size());
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    read_node(m, i, scene.nodes[i]);
    link_children(m, i, scene);
  }
  check_acyclic(scene);
}

// A chain of finite transforms can still overflow (scales of 1e30 on three levels).
void check_rest_transforms(const Scene& scene) {
  const std::vector<glm::mat4> globals = global_transforms(scene, rest_pose(scene));
  for (size_t i = 0; i < globals.size(); ++i)
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        if (!std::isfinite(globals[i][c][r]))
          fail("node " + std::to_string(i) +
               ": its world transform in the rest pose is not finite (the chain of node transforms overflows a float)");
}

void import_roots(const tinygltf::Model& m, Scene& scene) {
  if (m.scenes.empty()) {
    for (size_t i = 0; i < scene.nodes.size(); ++i)
      if (scene.nodes[i].parent < 0) scene.roots.push_back(int(i));
    return;
  }
  if (m.defaultScene < -1 || m.defaultScene >= int(m.scenes.size()))
    fail("default scene " + std::to_string(m.defaultScene) + " does not exist");
  const int chosen = std::max(m.defaultScene, 0);
  for (int root : m.scenes[size_t(chosen)].nodes) {
    if (root < 0 || size_t(root) >= scene.nodes.size())
      fail("scene " + std::to_string(chosen) + ": node " + std::to_string(root) + " does not exist");
    if (scene.nodes[size_t(root)].parent >= 0)
      fail("scene " + std::to_string(chosen) + ": node " + std::to_string(root) + " is not a root");
    scene.roots.push_back(root);
  }
}

}  // namespace pm::importer
