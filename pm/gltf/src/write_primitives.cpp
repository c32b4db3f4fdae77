// The planned wedges into glTF primitives, in the original meshes and their LOD copies, as the
// glTF-Validator wants them: unit normals and tangents, weights summing to 1 within float
// precision with no joint listed twice and joint 0 in unused slots, 16-bit indices where they
// fit, and carried attributes in their own component type where they are integers.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "write_internal.h"

namespace pm::writer {
namespace {

glm::vec3 unit_normal(glm::vec3 n) {
  double x = n.x, y = n.y, z = n.z, len = std::sqrt(x * x + y * y + z * z);
  if (!std::isfinite(len) || len < 1e-20) return {0.0f, 0.0f, 1.0f};
  return {float(x / len), float(y / len), float(z / len)};
}

void normalise_influences(JointSet& joints, WeightSet& weights, int sets) {
  const int used = 4 * sets;
  for (int k = 0; k < used; ++k)
    for (int l = 0; l < k; ++l)
      if (weights[k] > 0.0f && weights[l] > 0.0f && joints[l] == joints[k]) {
        weights[l] += weights[k];
        weights[k] = 0.0f;
      }
  double sum = 0.0;
  for (int k = 0; k < used; ++k) sum += std::max(0.0f, weights[k]);
  if (!(sum > 0.0) || !std::isfinite(sum)) {
    weights.fill(0.0f);
    weights[0] = 1.0f;
  } else {
    for (int k = 0; k < used; ++k) weights[k] = float(std::max(0.0f, weights[k]) / sum);
    int largest = 0;
    for (int k = 1; k < used; ++k)
      if (weights[k] > weights[largest]) largest = k;
    double others = 0.0;
    for (int k = 0; k < used; ++k)
      if (k != largest) others += weights[k];
    weights[largest] = float(1.0 - others);
  }
  for (int k = 0; k < kMaxInfluences; ++k)
    if (k >= used || weights[k] == 0.0f) {
      weights[k] = 0.0f;
      joints[k] = 0;
    }
}

// The inverse of the importer's normalisation: round to the nearest stored value, clamped.
void store_component(float x, int component, bool normalized, unsigned char* out) {
  auto put = [&](auto lo, auto hi, double scale) {
    using T = decltype(lo);
    const T v = T(std::clamp(std::round(double(x) * scale), double(lo), double(hi)));
    std::memcpy(out, &v, sizeof(T));
  };
  switch (component) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: put(int8_t(-127), int8_t(127), normalized ? 127.0 : 1.0); break;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: put(uint8_t(0), uint8_t(255), normalized ? 255.0 : 1.0); break;
    case TINYGLTF_COMPONENT_TYPE_SHORT: put(int16_t(-32767), int16_t(32767), normalized ? 32767.0 : 1.0); break;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: put(uint16_t(0), uint16_t(65535), normalized ? 65535.0 : 1.0); break;
    default: put(uint32_t(0), uint32_t(0xffffffffu), 1.0); break;
  }
}

void set_bounds(OutputDocument& doc, int accessor, const std::vector<float>& xyz) {
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(std::numeric_limits<float>::lowest());
  for (std::size_t i = 0; i + 2 < xyz.size(); i += 3) {
    lo = glm::min(lo, glm::vec3(xyz[i], xyz[i + 1], xyz[i + 2]));
    hi = glm::max(hi, glm::vec3(xyz[i], xyz[i + 1], xyz[i + 2]));
  }
  doc.model.accessors[accessor].minValues = {lo.x, lo.y, lo.z};
  doc.model.accessors[accessor].maxValues = {hi.x, hi.y, hi.z};
}

// An application-specific attribute stored as integers, written back in its own component type
// (each element padded to 4 bytes, as vertex data must be).
int add_integer_attribute(OutputDocument& doc, const VertexAttribute& a, const std::vector<float>& values, int type) {
  const int csize = tinygltf::GetComponentSizeInBytes(uint32_t(a.component_type));
  const std::size_t elem = std::size_t(csize * a.components), stride = (elem + 3) / 4 * 4;
  const std::size_t count = values.size() / std::size_t(a.components);
  std::vector<unsigned char> bytes(count * stride, 0);
  for (std::size_t i = 0; i < values.size(); ++i)
    store_component(values[i], a.component_type, a.normalized,
                    &bytes[i / std::size_t(a.components) * stride + i % std::size_t(a.components) * std::size_t(csize)]);
  tinygltf::Accessor acc;
  acc.bufferView = add_view(doc, bytes.data(), bytes.size(), TINYGLTF_TARGET_ARRAY_BUFFER);
  if (stride != elem) doc.model.bufferViews.back().byteStride = stride;
  acc.componentType = a.component_type;
  acc.normalized = a.normalized;
  acc.type = type;
  acc.count = count;
  doc.model.accessors.push_back(std::move(acc));
  return int(doc.model.accessors.size() - 1);
}

// A carried attribute as float (a tangent made unit, its w a sign), except an application-specific
// one stored as integers.
int add_attribute(OutputDocument& doc, const VertexAttribute& a) {
  static const int kTypes[] = {TINYGLTF_TYPE_SCALAR, TINYGLTF_TYPE_VEC2, TINYGLTF_TYPE_VEC3, TINYGLTF_TYPE_VEC4};
  const int type = kTypes[std::clamp(a.components, 1, 4) - 1];
  std::vector<float> values = a.values;
  if (a.kind == AttributeKind::kTangent && a.components == 4)
    for (std::size_t i = 0; i + 3 < values.size(); i += 4) {
      glm::vec3 t = unit_normal({values[i], values[i + 1], values[i + 2]});
      values[i] = t.x, values[i + 1] = t.y, values[i + 2] = t.z;
      values[i + 3] = values[i + 3] < 0.0f ? -1.0f : 1.0f;
    }
  const int accessor = a.kind != AttributeKind::kOther || a.component_type == TINYGLTF_COMPONENT_TYPE_FLOAT
                           ? add_accessor(doc, values, TINYGLTF_COMPONENT_TYPE_FLOAT, type, TINYGLTF_TARGET_ARRAY_BUFFER)
                           : add_integer_attribute(doc, a, values, type);
  if (a.target >= 0 && a.name == "POSITION") set_bounds(doc, accessor, values);
  return accessor;
}

// POSITION (with its bounds), NORMAL and TEXCOORD_0.
void write_base_vertices(OutputDocument& doc, std::map<std::string, int>& attrs, const PrimitiveOut& out) {
  int pos =
      add_accessor(doc, out.positions, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER);
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(std::numeric_limits<float>::lowest());
  for (const glm::vec3& p : out.positions) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  doc.model.accessors[pos].minValues = {lo.x, lo.y, lo.z};
  doc.model.accessors[pos].maxValues = {hi.x, hi.y, hi.z};
  attrs["POSITION"] = pos;
  if (!out.normals.empty()) {
    std::vector<glm::vec3> normals(out.normals.size());
    std::transform(out.normals.begin(), out.normals.end(), normals.begin(), unit_normal);
    attrs["NORMAL"] =
        add_accessor(doc, normals, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, TINYGLTF_TARGET_ARRAY_BUFFER);
  }
  if (!out.uvs.empty())
    attrs["TEXCOORD_0"] =
        add_accessor(doc, out.uvs, TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, TINYGLTF_TARGET_ARRAY_BUFFER);
}

// JOINTS_n (8-bit where every joint fits) and WEIGHTS_n, normalised.
void write_influences(OutputDocument& doc, std::map<std::string, int>& attrs, const PrimitiveOut& out) {
  std::vector<JointSet> joints = out.joints;
  std::vector<WeightSet> weights = out.weights;
  uint16_t max_joint = 0;
  for (std::size_t w = 0; w < joints.size(); ++w) {
    normalise_influences(joints[w], weights[w], out.influence_sets);
    for (uint16_t j : joints[w]) max_joint = std::max(max_joint, j);
  }
  // Set `set` of every wedge: 4 joints (stored as J) or 4 weights each.
  auto slots = [&](auto stored, const auto& from, int set) {
    std::vector<decltype(stored)> v(4 * from.size());
    for (std::size_t w = 0; w < from.size(); ++w)
      for (int k = 0; k < 4; ++k) v[4 * w + std::size_t(k)] = decltype(stored)(from[w][std::size_t(4 * set + k)]);
    return v;
  };
  for (int set = 0; set < out.influence_sets; ++set) {
    const std::string suffix = std::to_string(set);
    attrs["JOINTS_" + suffix] =
        max_joint < 256 ? add_accessor(doc, slots(uint8_t{}, joints, set), TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                       TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER)
                        : add_accessor(doc, slots(uint16_t{}, joints, set), TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                       TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
    attrs["WEIGHTS_" + suffix] = add_accessor(doc, slots(float{}, weights, set), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                              TINYGLTF_TYPE_VEC4, TINYGLTF_TARGET_ARRAY_BUFFER);
  }
}

// 16-bit indices where they fit (65535 is the primitive-restart value, never an index).
int write_indices(OutputDocument& doc, const PrimitiveOut& out) {
  if (out.positions.size() <= 0xffff) {
    std::vector<uint16_t> i16(out.indices.begin(), out.indices.end());
    return add_accessor(doc, i16, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_SCALAR,
                        TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  }
  return add_accessor(doc, out.indices, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR,
                      TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
}

void write_primitive(OutputDocument& doc, tinygltf::Primitive& prim, const PrimitiveOut& out) {
  write_base_vertices(doc, prim.attributes, out);
  if (out.influence_sets > 0) write_influences(doc, prim.attributes, out);
  for (const VertexAttribute& a : out.attributes) {
    const int accessor = add_attribute(doc, a);
    if (a.target < 0) {
      prim.attributes[a.name] = accessor;
    } else {
      if (std::size_t(a.target) >= prim.targets.size()) prim.targets.resize(std::size_t(a.target) + 1);
      prim.targets[std::size_t(a.target)][a.name] = accessor;
    }
  }
  prim.indices = write_indices(doc, out);
  prim.mode = TINYGLTF_MODE_TRIANGLES;
}

// Writes the planned wedges into mesh `mesh_index` (source mesh `source_mesh` or a LOD copy of
// it). A discrete level may leave a primitive without faces: it is dropped from that mesh (no
// accessor may be empty).
void write_mesh(OutputDocument& doc, int mesh_index, const std::map<Key, PrimitiveOut>& outs, int source_mesh,
                Mode mode) {
  tinygltf::Mesh& mesh = doc.model.meshes[mesh_index];
  std::vector<tinygltf::Primitive> prims;
  for (std::size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
    auto it = outs.find({source_mesh, int(pi)});
    if (it == outs.end()) {
      prims.push_back(std::move(mesh.primitives[pi]));
      continue;
    }
    if (it->second.indices.empty()) {
      if (mode == Mode::kContainer && mesh_index == source_mesh) fail("mesh ", source_mesh, " primitive ", pi, ": no faces");
      continue;
    }
    tinygltf::Primitive prim = std::move(mesh.primitives[pi]);
    write_primitive(doc, prim, it->second);
    prims.push_back(std::move(prim));
  }
  if (prims.empty()) fail("mesh ", source_mesh, ": no triangles left at the chosen level");
  doc.model.meshes[mesh_index].primitives = std::move(prims);
}

}  // namespace

void write_primitives(OutputDocument& doc, const WritePlan& plan, const LodMeshes& lod_mesh, Mode mode) {
  for (int mi : plan.touched_meshes) write_mesh(doc, mi, plan.out, mi, mode);
  for (std::size_t k = 0; k < plan.fractions.size(); ++k)
    for (int mi : plan.touched_meshes) write_mesh(doc, lod_mesh.at({int(k), mi}), plan.lod_out[k], mi, mode);
}

}  // namespace pm::writer
