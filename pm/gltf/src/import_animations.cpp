// Animations into clips: each channel's target (a node's translation, rotation or scale, or its
// mesh's morph weights), its sampler's interpolation and keys, checked; channels this library
// cannot play (unknown paths, animated matrices, weights of nodes without morph targets) are
// dropped with a warning.
#include <algorithm>
#include <cmath>

#include "import_internal.h"

namespace pm::importer {
namespace {

// What a channel animates, or that it is left out.
struct ChannelTarget {
  enum class Use { kRead, kNoMorphTargets, kDropped } use = Use::kRead;
  AnimPath path = AnimPath::kTranslation;  // unless weights
  bool weights = false;
  int type = TINYGLTF_TYPE_VEC3;  // of a translation, rotation or scale output
  size_t targets = 0;             // morph targets weighed (weights)
};

// The channel's target (its node checked to exist); a dropped one is warned about here.
ChannelTarget channel_target(const tinygltf::Model& m, Scene& scene, const tinygltf::AnimationChannel& ch,
                             const std::string& clabel) {
  ChannelTarget out;
  if (ch.target_path == "translation") {
    out.path = AnimPath::kTranslation;
  } else if (ch.target_path == "rotation") {
    out.path = AnimPath::kRotation;
    out.type = TINYGLTF_TYPE_VEC4;
  } else if (ch.target_path == "scale") {
    out.path = AnimPath::kScale;
  } else if (ch.target_path == "weights") {
    const tinygltf::Node& node = m.nodes[size_t(ch.target_node)];
    out.weights = true;
    out.targets = node.mesh >= 0 && size_t(node.mesh) < m.meshes.size() && !m.meshes[size_t(node.mesh)].primitives.empty()
                      ? m.meshes[size_t(node.mesh)].primitives[0].targets.size()
                      : 0;
    if (out.targets == 0) out.use = ChannelTarget::Use::kNoMorphTargets;  // nothing to weigh: ignored
    return out;
  } else {
    scene.warnings.push_back(clabel + ": target path '" + ch.target_path + "' dropped");
    out.use = ChannelTarget::Use::kDropped;
    return out;
  }
  if (scene.nodes[size_t(ch.target_node)].has_matrix) {
    scene.warnings.push_back(clabel + " animates node " + std::to_string(ch.target_node) +
                             ", which has a matrix (glTF forbids it): dropped");
    out.use = ChannelTarget::Use::kDropped;
  }
  return out;
}

Interpolation interpolation(const tinygltf::AnimationSampler& sampler, const std::string& slabel) {
  if (sampler.interpolation == "LINEAR" || sampler.interpolation.empty()) return Interpolation::kLinear;
  if (sampler.interpolation == "STEP") return Interpolation::kStep;
  if (sampler.interpolation == "CUBICSPLINE") return Interpolation::kCubicSpline;
  fail(slabel + ": unknown interpolation '" + sampler.interpolation + "'");
}

std::vector<float> read_times(ImportContext& ctx, const tinygltf::AnimationSampler& sampler, const std::string& slabel) {
  std::vector<float> times = read<float>(ctx, sampler.input, TINYGLTF_TYPE_SCALAR, {kFloat}, slabel + " input");
  if (times.empty()) fail(slabel + ": input has no keys");
  for (size_t k = 1; k < times.size(); ++k)
    if (times[k] < times[k - 1]) fail(slabel + ": key times decrease at key " + std::to_string(k));
  return times;
}

// The output of a weights channel: `targets` weights per key (3 x that for CUBICSPLINE).
std::vector<float> read_weights(ImportContext& ctx, const tinygltf::AnimationSampler& sampler, const Channel& out,
                                size_t targets, const std::string& slabel) {
  std::vector<float> values = read<float>(ctx, sampler.output, TINYGLTF_TYPE_SCALAR,
                                          {kFloat, kByteN, kUByteN, kShortN, kUShortN}, slabel + " output");
  const size_t per_key = targets * (out.interpolation == Interpolation::kCubicSpline ? 3 : 1);
  if (values.size() != out.times.size() * per_key)
    fail(slabel + ": output has " + std::to_string(values.size()) + " weights for " + std::to_string(out.times.size()) +
         " keys of " + std::to_string(targets) + " targets");
  return values;
}

// The output of a translation, rotation or scale channel: one `type` per key (3 for CUBICSPLINE).
std::vector<float> read_transforms(ImportContext& ctx, const tinygltf::AnimationSampler& sampler, const Channel& out,
                                   int type, const std::string& slabel) {
  std::vector<float> values =
      out.path == AnimPath::kRotation
          ? read<float>(ctx, sampler.output, type, {kFloat, kByteN, kUByteN, kShortN, kUShortN}, slabel + " output")
          : read<float>(ctx, sampler.output, type, {kFloat}, slabel + " output");
  const bool cubic = out.interpolation == Interpolation::kCubicSpline;
  const size_t per_key = size_t(type_components(type)) * (cubic ? 3 : 1);
  if (values.size() != out.times.size() * per_key)
    fail(slabel + ": output has " + std::to_string(values.size() / size_t(type_components(type))) + " values for " +
         std::to_string(out.times.size()) + " keys");
  return values;
}

// The clip's time span so far; `any` once a channel is in it.
struct Span {
  bool any = false;
  float start = 0.0f, end = 0.0f;
};

void extend(Span& span, const std::vector<float>& times) {
  span.start = span.any ? std::min(span.start, times.front()) : times.front();
  span.end = span.any ? std::max(span.end, times.back()) : times.back();
  span.any = true;
}

// Channel c of animation `src` into `clip`; `morph_channels` counts the weight channels of nodes
// without morph targets.
void import_channel(ImportContext& ctx, Scene& scene, const tinygltf::Animation& src, size_t c,
                    const std::string& label, Clip& clip, Span& span, int& morph_channels) {
  const tinygltf::AnimationChannel& ch = src.channels[c];
  const std::string clabel = label + " channel " + std::to_string(c);
  if (ch.sampler < 0 || size_t(ch.sampler) >= src.samplers.size())
    fail(clabel + ": sampler " + std::to_string(ch.sampler) + " does not exist");
  if (ch.target_node == -1) return;  // glTF: a channel without a node is ignored
  if (ch.target_node < 0 || size_t(ch.target_node) >= scene.nodes.size())
    fail(clabel + ": target node " + std::to_string(ch.target_node) + " does not exist");
  const ChannelTarget target = channel_target(ctx.model, scene, ch, clabel);
  if (target.use == ChannelTarget::Use::kNoMorphTargets) ++morph_channels;
  if (target.use != ChannelTarget::Use::kRead) return;
  const tinygltf::AnimationSampler& sampler = src.samplers[size_t(ch.sampler)];
  const std::string slabel = label + " sampler " + std::to_string(ch.sampler);
  Channel out;
  out.node = ch.target_node;
  if (!target.weights) out.path = target.path;
  out.interpolation = interpolation(sampler, slabel);
  out.times = read_times(ctx, sampler, slabel);
  if (target.weights) {
    out.values = read_weights(ctx, sampler, out, target.targets, slabel);
    extend(span, out.times);
    clip.weight_channels.push_back(std::move(out));
  } else {
    out.values = read_transforms(ctx, sampler, out, target.type, slabel);
    extend(span, out.times);
    clip.channels.push_back(std::move(out));
  }
}

}  // namespace

void import_clips(ImportContext& ctx, Scene& scene) {
  for (size_t a = 0; a < ctx.model.animations.size(); ++a) {
    const tinygltf::Animation& src = ctx.model.animations[a];
    const std::string label = "animation " + std::to_string(a);
    Clip clip;
    clip.name = src.name;
    Span span;
    int morph_channels = 0;
    for (size_t c = 0; c < src.channels.size(); ++c) import_channel(ctx, scene, src, c, label, clip, span, morph_channels);
    if (span.any) {
      clip.start = span.start;
      clip.end = span.end;
    }
    if (span.any && !std::isfinite(clip.end - clip.start))
      fail(label + ": key times span " + num(clip.start) + " to " + num(clip.end) + " s, which overflows a float");
    if (morph_channels > 0)
      scene.warnings.push_back(label + ": " + std::to_string(morph_channels) +
                               " weight channel(s) animate nodes without morph targets: ignored");
    scene.clips.push_back(std::move(clip));
  }
}

}  // namespace pm::importer
