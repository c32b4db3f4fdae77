// The imported model: node hierarchy, skins, animation clips and triangle primitives.
// Plain data (standard library + GLM); produced by load_scene() (gltf_import.h), consumed by the
// builder, the evaluation and the tests. Units are the file's (glTF: metres).
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace pm {

// Influences per wedge: each JOINTS_n/WEIGHTS_n set gives 4; up to 4 sets (the most exporters
// write). A domain uses (and the builder's per-pair work loops over) only its own 4 x sets.
constexpr int kMaxInfluenceSets = 4;
constexpr int kMaxInfluences = 4 * kMaxInfluenceSets;
using JointSet = std::array<uint16_t, kMaxInfluences>;
using WeightSet = std::array<float, kMaxInfluences>;

struct Node {
  std::string name;
  int parent = -1;              // -1 for a root
  std::vector<int> children;
  // Rest transform. A node given by a matrix has has_matrix = true and is never animated
  // (glTF forbids animating it); otherwise local = T * R * S.
  bool has_matrix = false;
  glm::mat4 matrix{1.0f};
  glm::vec3 translation{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};  // glm order: w, x, y, z
  glm::vec3 scale{1.0f};
  int mesh = -1;  // glTF mesh index, -1 if none
  int skin = -1;  // glTF skin index, -1 if none
  std::vector<float> weights;  // default morph target weights: the node's, else its mesh's
};

struct Skin {
  std::string name;
  std::vector<int> joints;                 // node indices; JOINTS_n values index this list
  std::vector<glm::mat4> inverse_bind;     // one per joint (identity when the file has none)
};

enum class Interpolation { kLinear, kStep, kCubicSpline };
enum class AnimPath { kTranslation, kRotation, kScale };

struct Channel {
  int node = -1;
  AnimPath path = AnimPath::kTranslation;
  Interpolation interpolation = Interpolation::kLinear;
  std::vector<float> times;   // seconds, strictly increasing
  // Per key: 3 (T, S) or 4 (R, x y z w as in glTF) floats; CUBICSPLINE stores
  // in-tangent, value, out-tangent per key (3 x that), as in glTF.
  std::vector<float> values;
};

struct Clip {
  std::string name;
  std::vector<Channel> channels;  // translation, rotation, scale
  // Morph target weights of a node (path "weights"): each key holds one value per target of the
  // node's mesh (3 x that for CUBICSPLINE), `path` unused.
  std::vector<Channel> weight_channels;
  float start = 0.0f;             // earliest key time
  float end = 0.0f;               // latest key time
};

// How a carried vertex attribute is interpolated when a collapse makes a new wedge (wedge_attributes.h).
enum class AttributeKind : uint8_t {
  kTangent,   // TANGENT: xyz re-orthogonalised to the normal and renormalised, w (handedness) kept
  kColor,     // COLOR_n: clamped to [0, 1]
  kTexcoord,  // TEXCOORD_n, n >= 1
  kOther,     // application-specific _NAME
  kMorph,     // a morph target's delta (POSITION, NORMAL, TANGENT, ...): plain interpolation
};

// A vertex attribute other than POSITION, NORMAL, TEXCOORD_0, JOINTS_n and WEIGHTS_n, or one
// morph target's delta, per wedge. Carried through simplification and into every output.
struct VertexAttribute {
  std::string name;     // glTF semantic ("TANGENT", "COLOR_0", "TEXCOORD_1", "_ID"); in a target, its key
  int target = -1;      // morph target index, -1 for a vertex attribute
  AttributeKind kind = AttributeKind::kOther;
  int components = 0;   // 1 .. 4
  int component_type = 5126;  // as stored in the source (glTF componentType), for the writer
  bool normalized = false;
  std::vector<float> values;  // components per wedge (normalised integers as floats)
};

// One glTF primitive, triangulated, every wedge (glTF vertex) kept as stored.
struct Primitive {
  int mesh = -1;        // glTF mesh index
  int index = -1;       // primitive index within that mesh
  int material = -1;
  int skin = -1;        // skin of the first node that instances this mesh, -1 if static
  int node = -1;        // that node
  std::vector<glm::vec3> positions;
  std::vector<glm::vec3> normals;    // empty if the file has none
  std::vector<glm::vec2> uvs;        // TEXCOORD_0, empty if none
  int influence_sets = 0;            // 0 (static), else JOINTS_0 .. JOINTS_{n-1}: 1 .. kMaxInfluenceSets
  std::vector<JointSet> joints;      // per wedge, unused slots 0
  std::vector<WeightSet> weights;    // per wedge, unused slots 0; as stored (not renormalised)
  std::vector<uint32_t> indices;     // 3 per triangle (strips and fans are converted on import)
  std::vector<VertexAttribute> attributes;  // the rest, vertex attributes first, then morph targets
  std::vector<std::string> dropped;  // attributes present in the file but not carried
};

// Opaque handle on the parsed source document, kept so the container writer can copy
// everything it does not rewrite (materials, images, animations, extensions).
struct SourceDocument;

struct Scene {
  std::vector<Node> nodes;
  std::vector<int> roots;           // root nodes of the default scene (all roots if none)
  std::vector<Skin> skins;
  std::vector<Clip> clips;
  std::vector<Primitive> primitives;
  std::vector<std::string> warnings;  // non-fatal oddities found on import
  std::shared_ptr<const SourceDocument> source;
};

}  // namespace pm
