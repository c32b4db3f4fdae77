// The extension's JSON (docs/format.md): its version, the training poses and per domain its
// primitives and arrays, each array in a view of the output buffer. Every number written must
// fit what the reader takes back: finite (JSON has no inf or NaN; tinygltf would write null) and
// counts within an int.
#include <algorithm>
#include <cmath>
#include <limits>

#include "write_internal.h"

namespace pm::writer {
namespace {

Value finite(double v, const char* what) {
  if (!std::isfinite(v)) fail(what, " ", v, " is not finite");
  return Value(v);
}

Value u32(uint64_t x, const char* what) {
  if (x > uint64_t(std::numeric_limits<int>::max())) fail(what, ": ", x, " does not fit the JSON reader's ints");
  return Value(int(x));
}

// Empty arrays have no buffer view (glTF forbids zero-length views): -1, see docs/format.md.
template <class T>
Value array_view(OutputDocument& doc, const std::vector<T>& items) {
  if (items.empty()) return Value(-1);
  return Value(add_view(doc, items.data(), items.size() * sizeof(T), 0));
}

// The lowest version whose fields are used (docs/format.md): 2.3 for split costs, 2.2 for more
// than 2 influence sets, 2.1 for carried attributes or morph targets (and morph poses), else 2.0.
std::string format_version(const BuildResult& result) {
  int minor = 0;
  for (const ProgressiveMesh& pm : result.domains) {
    if (!pm.attributes.empty()) minor = std::max(minor, 1);
    if (pm.influence_sets > 2) minor = std::max(minor, 2);
    if (!pm.costs.empty()) minor = std::max(minor, 3);
  }
  for (const PoseSpec& pose : result.poses)
    if (pose.kind == PoseSpec::Kind::kMorph) minor = std::max(minor, 1);
  return std::to_string(kArraysFormatMajor) + "." + std::to_string(minor);
}

// A training pose; a frame's clip index counts the clips left in the output.
Value pose_json(const PoseSpec& pose, const std::vector<int>& removed_animations) {
  Value::Object o;
  switch (pose.kind) {
    case PoseSpec::Kind::kBind:
      o["kind"] = Value(std::string("bind"));
      break;
    case PoseSpec::Kind::kFrame: {
      int clip = pose.clip;
      for (int removed : removed_animations)
        if (removed < pose.clip) --clip;
      o["kind"] = Value(std::string("frame"));
      o["clip"] = Value(clip);
      o["time"] = finite(pose.time, "training pose time");
    } break;
    case PoseSpec::Kind::kExtreme:
      o["kind"] = Value(std::string("extreme"));
      o["joint"] = Value(pose.joint);
      o["axis"] = Value(pose.axis);
      o["angle"] = finite(pose.angle, "training pose angle");
      break;
    case PoseSpec::Kind::kMorph:
      o["kind"] = Value(std::string("morph"));
      o["target"] = Value(pose.target);
      break;
  }
  return Value(std::move(o));
}

Value::Object primitive_ref(const PmPrimitive& p) {
  Value::Object po;
  po["mesh"] = Value(p.mesh);
  po["primitive"] = Value(p.primitive);
  return po;
}

// What both layouts' extension objects start with: the version and the training poses.
Value::Object extension_root(const std::string& version, const BuildResult& result, const std::vector<int>& removed_animations) {
  Value::Object ext;
  ext["version"] = Value(version);
  Value::Array poses;
  for (const PoseSpec& pose : result.poses) poses.push_back(pose_json(pose, removed_animations));
  ext["poses"] = Value(std::move(poses));
  return ext;
}

void install(OutputDocument& doc, Value::Object ext) {
  doc.model.extensions[kExtensionName] = Value(std::move(ext));
  use_extension(doc.model, kExtensionName);
}

Value domain_json(OutputDocument& doc, const ProgressiveMesh& pm) {
  Value::Object o;
  o["skin"] = Value(pm.skin);
  o["vsplitCount"] = u32(pm.vsplit_count(), "vsplitCount");
  o["influenceSets"] = Value(pm.influence_sets);
  Value::Array prims;
  for (const PmPrimitive& p : pm.primitives) {
    Value::Object po = primitive_ref(p);
    po["baseWedges"] = u32(p.base_wedges, "baseWedges");
    po["baseFaces"] = u32(p.base_faces, "baseFaces");
    prims.push_back(Value(std::move(po)));
  }
  o["primitives"] = Value(std::move(prims));
  std::vector<uint32_t> corners;
  corners.reserve(3 * pm.corners.size());
  for (const CornerChange& c : pm.corners) corners.insert(corners.end(), {c.corner, c.coarse, c.fine});
  o["baseIndices"] = array_view(doc, pm.base_indices);
  o["cornerOffsets"] = array_view(doc, pm.corner_offsets);
  o["corners"] = array_view(doc, corners);
  o["faceOffsets"] = array_view(doc, pm.face_offsets);
  o["faces"] = array_view(doc, pm.face_wedges);
  o["errors"] = array_view(doc, pm.errors);
  if (!pm.costs.empty()) o["costs"] = array_view(doc, pm.costs);
  o["parents"] = array_view(doc, pm.parent);
  return Value(std::move(o));
}

}  // namespace

void write_extension(OutputDocument& doc, const BuildResult& result, const std::vector<int>& removed_animations) {
  Value::Object ext = extension_root(format_version(result), result, removed_animations);
  Value::Array domains;
  for (const ProgressiveMesh& pm : result.domains) domains.push_back(domain_json(doc, pm));
  ext["domains"] = Value(std::move(domains));
  install(doc, std::move(ext));
}

void write_stream_extension(OutputDocument& doc, const BuildResult& result, const std::vector<int>& removed_animations,
                            int bases_view, int splits_view) {
  Value::Object ext = extension_root(std::to_string(kFormatMajor) + "." + std::to_string(kFormatMinor), result, removed_animations);
  Value::Array domains;
  for (const ProgressiveMesh& pm : result.domains) {
    Value::Object o;
    o["skin"] = Value(pm.skin);
    Value::Array prims;
    for (const PmPrimitive& p : pm.primitives) prims.push_back(Value(primitive_ref(p)));
    o["primitives"] = Value(std::move(prims));
    domains.push_back(Value(std::move(o)));
  }
  ext["domains"] = Value(std::move(domains));
  ext["stream"] = Value(Value::Array{Value(bases_view), Value(splits_view)});
  install(doc, std::move(ext));
}

}  // namespace pm::writer
