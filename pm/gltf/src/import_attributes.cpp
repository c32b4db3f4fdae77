// The attributes a primitive carries besides positions, normals, first uvs and influences:
// TANGENT, COLOR_n, TEXCOORD_n (n >= 1), _NAME and every morph target's deltas, read as floats
// (normalised integers as their values), each recorded with how it was stored so the container
// writer can store it the same way.
#include <algorithm>
#include <cstring>

#include "import_internal.h"

namespace pm::importer {
namespace {

// NAME is prefix followed by digits only.
bool numbered(const std::string& name, const char* prefix) {
  const std::size_t len = std::strlen(prefix);
  return name.size() > len && name.compare(0, len, prefix) == 0 &&
         std::all_of(name.begin() + long(len), name.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// Attribute `name` (of morph target `target`, or -1) from `accessor`, read as `kind` allows.
void add_attribute(ImportContext& ctx, Primitive& prim, const std::string& name, int target, int accessor,
                   AttributeKind kind, const std::string& label) {
  const std::size_t n = prim.positions.size();
  const std::string what = label + (target >= 0 ? " target " + std::to_string(target) + " " : " ") + name;
  if (accessor < 0 || size_t(accessor) >= ctx.model.accessors.size())
    fail(what + ": accessor " + std::to_string(accessor) + " does not exist");
  const tinygltf::Accessor& a = ctx.model.accessors[size_t(accessor)];
  int type = a.type;
  std::vector<float> values;
  if (kind == AttributeKind::kTangent) {
    type = TINYGLTF_TYPE_VEC4;
    values = read<float>(ctx, accessor, type, {kFloat, kByteN, kShortN}, what);
  } else if (kind == AttributeKind::kColor) {
    if (type != TINYGLTF_TYPE_VEC4) type = TINYGLTF_TYPE_VEC3;
    values = read<float>(ctx, accessor, type, {kFloat, kUByteN, kUShortN}, what);
  } else if (kind == AttributeKind::kTexcoord) {
    type = TINYGLTF_TYPE_VEC2;
    values = read<float>(ctx, accessor, type, {kFloat, kByteN, kUByteN, kShortN, kUShortN}, what);
  } else {
    if (type_components(type) < 1 || type_components(type) > 4)
      fail("accessor " + std::to_string(accessor) + " (" + what + "): type " + type_name(type) +
           " is not SCALAR or VEC2..VEC4");
    values = read<float>(ctx, accessor, type,
                         {kFloat, kByteN, kUByteN, kShortN, kUShortN, kUByte, kUShort, kUInt, kByte, kShort}, what);
  }
  const int components = type_components(type);
  if (values.size() != n * size_t(components))
    fail("accessor " + std::to_string(accessor) + " (" + what + "): count " +
         std::to_string(values.size() / size_t(components)) + " differs from POSITION count " + std::to_string(n));
  VertexAttribute out;
  out.name = name;
  out.target = target;
  out.kind = kind;
  out.components = components;
  out.component_type = a.componentType;
  out.normalized = a.normalized;
  out.values = std::move(values);
  prim.attributes.push_back(std::move(out));
}

}  // namespace

void import_attributes(ImportContext& ctx, Primitive& prim, const tinygltf::Primitive& src, const std::string& label,
                       std::set<std::string>& carried) {
  for (const auto& [name, accessor] : src.attributes) {
    if (carried.count(name)) continue;
    AttributeKind kind;
    if (name == "TANGENT")
      kind = AttributeKind::kTangent;
    else if (numbered(name, "COLOR_"))
      kind = AttributeKind::kColor;
    else if (numbered(name, "TEXCOORD_"))
      kind = AttributeKind::kTexcoord;
    else if (name.rfind("_", 0) == 0)
      kind = AttributeKind::kOther;
    else
      continue;  // JOINTS_n / WEIGHTS_n past the carried sets, unknown names: listed as dropped
    add_attribute(ctx, prim, name, -1, accessor, kind, label);
    carried.insert(name);
  }
  for (size_t t = 0; t < src.targets.size(); ++t)
    for (const auto& [name, accessor] : src.targets[t]) add_attribute(ctx, prim, name, int(t), accessor, AttributeKind::kMorph, label);
}

}  // namespace pm::importer
