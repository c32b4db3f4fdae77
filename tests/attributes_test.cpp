// Every vertex attribute survives: Testwuson given TEXCOORD_1, COLOR_0, TANGENT and a morph
// target (and a material reading TEXCOORD_1) by scripts/add_attributes.py, through the
// container, --ratio and --lods; morph poses make a collapse that ruins the morph pay. The derived attributes are affine in TEXCOORD_0, so interpolating with one t keeps the
// relations exactly; tangents stay unit, orthogonal to the normal, and never blend handedness.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "pm/build.h"
#include "pm/container.h"
#include "pm/geomorph.h"
#include "pm/gltf_import.h"
#include "pm/lod_state.h"
#include "pm/select.h"
#include "eval/metric.h"
#include "eval/posing.h"
#include "eval/quality.h"
#include "test_data.h"

namespace pm {
namespace {

using json = nlohmann::json;

// Testwuson rewritten by scripts/`script`, under a name of this test process's own: ctest runs
// these tests in parallel processes, and temp_path() removes what it names, so a shared file
// could vanish under another process that is reading it.
std::string testwuson_made_by(const std::string& script, const std::string& name) {
  const std::string out = test::temp_path(name + "." + std::to_string(getpid()) + ".glb");
  std::string log;
  const int rc = test::run_command("python3 '" PM_SOURCE_DIR "/scripts/" + script + "' '" +
                                       test::test_model("Testwuson.glb") + "' '" + out + "'",
                                   &log);
  if (rc != 0) throw std::runtime_error(script + " failed: " + log);
  return out;
}

// Testwuson with the attributes added, made once per process.
const std::string& augmented_testwuson() {
  static const std::string path = testwuson_made_by("add_attributes.py", "testwuson_attributes");
  return path;
}

// The SKELPM_progressive_mesh version a .glb container declares ("" when it has none).
std::string container_version(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  const std::string b((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  if (b.size() < 20) return "";
  uint32_t n = 0;
  std::memcpy(&n, b.data() + 12, 4);
  const json doc = json::parse(b.substr(20, n), nullptr, false);
  if (doc.is_discarded()) return "";
  return doc.value("/extensions/SKELPM_progressive_mesh/version"_json_pointer, std::string());
}

int pmbuild(const std::string& args, std::string* out) {
  return test::run_command(std::string("'") + PM_PMBUILD + "' " + args, out);
}

void expect_validator_clean(const std::string& path) {
  std::string log;
  test::run_command("'" PM_SOURCE_DIR "/scripts/validate_gltf.sh' '" + path + "'", &log);
  EXPECT_NE(log.find("\"numErrors\":0"), std::string::npos) << path << ": " << log;
}

Scene load(const std::string& path) {
  auto s = load_scene(path);
  if (!s) throw std::runtime_error(s.error().message);
  return std::move(*s);
}

const VertexAttribute* find(const std::vector<VertexAttribute>& list, const std::string& name) {
  for (const VertexAttribute& a : list)
    if (a.target < 0 && a.name == name) return &a;
  return nullptr;
}

// The relations add_attributes.py sets up, checked on every wedge of a primitive, and no face
// whose corners disagree in handedness.
void expect_attribute_relations(const Primitive& p, const std::string& where) {
  SCOPED_TRACE(where);
  const VertexAttribute* uv1 = find(p.attributes, "TEXCOORD_1");
  const VertexAttribute* color = find(p.attributes, "COLOR_0");
  const VertexAttribute* tangent = find(p.attributes, "TANGENT");
  ASSERT_TRUE(uv1 && color && tangent);
  ASSERT_EQ(p.uvs.size(), p.positions.size());
  ASSERT_EQ(p.normals.size(), p.positions.size());
  ASSERT_EQ(uv1->components, 2);
  ASSERT_EQ(color->components, 4);
  ASSERT_EQ(tangent->components, 4);
  std::size_t bad_uv = 0, bad_color = 0, bad_tangent = 0;
  for (std::size_t v = 0; v < p.positions.size(); ++v) {
    const glm::vec2 uv = p.uvs[v];
    const float* t1 = &uv1->values[2 * v];
    const float* c = &color->values[4 * v];
    const float* t = &tangent->values[4 * v];
    bad_uv += std::abs(t1[0] - (0.5f * uv.x + 0.25f)) > 1e-5f || std::abs(t1[1] - (0.5f * uv.y + 0.25f)) > 1e-5f;
    bad_color += std::abs(c[0] - (0.25f + 0.5f * uv.x)) > 1e-5f || std::abs(c[1] - (0.25f + 0.5f * uv.y)) > 1e-5f ||
                 std::abs(c[2] - 0.5f) > 1e-6f || std::abs(c[3] - 1.0f) > 1e-6f;
    const glm::vec3 tv(t[0], t[1], t[2]);
    bad_tangent += std::abs(glm::length(tv) - 1.0f) > 1e-4f ||
                   std::abs(glm::dot(tv, glm::normalize(p.normals[v]))) > 1e-3f || std::abs(t[3]) != 1.0f;
  }
  EXPECT_EQ(bad_uv, 0u) << "TEXCOORD_1 not interpolated with TEXCOORD_0's t";
  EXPECT_EQ(bad_color, 0u) << "COLOR_0 not interpolated with TEXCOORD_0's t";
  EXPECT_EQ(bad_tangent, 0u) << "tangents not unit, orthogonal to the normal, w = +-1";
  std::size_t mixed = 0;
  for (std::size_t f = 0; f + 2 < p.indices.size(); f += 3) {
    const float w0 = tangent->values[4 * p.indices[f] + 3];
    mixed += tangent->values[4 * p.indices[f + 1] + 3] != w0 || tangent->values[4 * p.indices[f + 2] + 3] != w0;
  }
  EXPECT_EQ(mixed, 0u) << "faces whose corners differ in handedness";
  // The morph target: deltas at most 0.08 long at the input's wedges, so at every interpolated one.
  ASSERT_EQ(p.attributes.size(), 4u);
  const VertexAttribute& swell = p.attributes[3];
  ASSERT_EQ(swell.target, 0);
  ASSERT_EQ(swell.name, "POSITION");
  std::size_t outside = 0;
  for (std::size_t v = 0; v < p.positions.size(); ++v)
    outside += glm::length(glm::vec3(swell.values[3 * v], swell.values[3 * v + 1], swell.values[3 * v + 2])) > 0.08f + 1e-6f;
  EXPECT_EQ(outside, 0u) << "morph deltas outside the input's";
}

// Mesh weights and the weights animation are kept, and every primitive has the mesh's target.
void expect_morph_kept(const std::string& path) {
  std::string log;
  ASSERT_EQ(test::run_command("python3 -c \"import json,struct,sys;b=open(sys.argv[1],'rb').read();"
                              "n=struct.unpack('<I',b[12:16])[0];d=json.loads(b[20:20+n]);"
                              "print(json.dumps({'weights':[m.get('weights') for m in d['meshes']],"
                              "'targets':[len(p.get('targets',[])) for m in d['meshes'] for p in m['primitives']],"
                              "'paths':[c['target']['path'] for a in d['animations'] if a.get('name')=='swell' "
                              "for c in a['channels']]}))\" '" +
                                  path + "'",
                              &log),
            0)
      << log;
  const json j = json::parse(log);
  for (const json& w : j["weights"]) EXPECT_EQ(w, json::array({0.0})) << log;
  for (const json& t : j["targets"]) EXPECT_EQ(t, 1) << log;
  EXPECT_EQ(j["paths"], json::array({"weights"})) << log;
}

// The material add_attributes.py gave an occlusion texture on TEXCOORD_1 finds it on every
// primitive that uses the material.
void expect_texcoord1_found(const std::string& path, const Scene& scene) {
  for (const Primitive& p : scene.primitives) {
    ASSERT_GE(p.material, 0);
    EXPECT_NE(find(p.attributes, "TEXCOORD_1"), nullptr) << path << " mesh " << p.mesh;
  }
}

TEST(Attributes, ImportedFromTheAugmentedModel) {
  Scene s = load(augmented_testwuson());
  ASSERT_EQ(s.primitives.size(), 1u);
  EXPECT_TRUE(s.primitives[0].dropped.empty());
  ASSERT_EQ(s.primitives[0].attributes.size(), 4u);
  EXPECT_EQ(s.primitives[0].attributes[3].target, 0);
  expect_attribute_relations(s.primitives[0], "input");
}

// Finest level of the container = the input, corner by corner, every attribute included.
TEST(Attributes, ContainerFinestLevelEqualsInput) {
  Scene scene = load(augmented_testwuson());
  auto result = build_progressive_meshes(scene, BuildOptions{});
  ASSERT_TRUE(result) << result.error().message;
  const std::string path = test::temp_path("testwuson_attributes.pm.glb");
  auto w = write_container(scene, *result, path);
  ASSERT_TRUE(w) << w.error().message;
  expect_validator_clean(path);
  auto c = load_container(path);
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_EQ(c->domains.size(), 1u);
  const ProgressiveMesh& pm = c->domains[0];
  ASSERT_EQ(pm.attributes.size(), 4u);  // COLOR_0, TANGENT, TEXCOORD_1, target 0 POSITION
  EXPECT_EQ(container_version(path), "2.3");  // it uses 2.1's fields, and the builder's split costs (2.3)

  // Faces keyed by their corner positions (rotated to start at the smallest), valued by every
  // corner's attributes, in both.
  using Corner = std::array<float, 3>;
  using Key = std::array<Corner, 3>;
  auto canonical = [](Key k, std::vector<float>* attrs) {
    const int start = int(std::min_element(k.begin(), k.end()) - k.begin());
    std::rotate(k.begin(), k.begin() + start, k.end());
    const std::size_t per = attrs->size() / 3;
    std::rotate(attrs->begin(), attrs->begin() + long(start * per), attrs->end());
    return k;
  };
  std::map<Key, std::vector<std::vector<float>>> input, finest;
  const Primitive& src = scene.primitives[0];
  for (std::size_t f = 0; f + 2 < src.indices.size(); f += 3) {
    Key k;
    std::vector<float> attrs;
    for (int j = 0; j < 3; ++j) {
      const uint32_t v = src.indices[f + j];
      k[j] = {src.positions[v].x, src.positions[v].y, src.positions[v].z};
      for (const VertexAttribute& a : src.attributes)  // the layout's order: (target, name)
        attrs.insert(attrs.end(), a.values.begin() + v * a.components, a.values.begin() + (v + 1) * a.components);
    }
    if (k[0] == k[1] || k[1] == k[2] || k[0] == k[2]) continue;  // degenerate: not part of the PM
    Key key = canonical(k, &attrs);
    input[key].push_back(attrs);
  }
  const LevelMesh lm = level_mesh(pm, pm.vsplit_count());
  for (std::size_t f = 0; f < pm.face_count(); ++f) {
    Key k;
    std::vector<float> attrs;
    for (int j = 0; j < 3; ++j) {
      const uint32_t w = lm.indices[3 * f + j];
      k[j] = {pm.positions[w].x, pm.positions[w].y, pm.positions[w].z};
      for (const VertexAttribute& a : pm.attributes)
        attrs.insert(attrs.end(), a.values.begin() + w * a.components, a.values.begin() + (w + 1) * a.components);
    }
    Key key = canonical(k, &attrs);
    finest[key].push_back(attrs);
  }
  ASSERT_EQ(input.size(), finest.size());
  std::size_t differ = 0;
  for (auto& [key, list] : input) {
    auto it = finest.find(key);
    ASSERT_NE(it, finest.end());
    ASSERT_EQ(list.size(), it->second.size());
    std::sort(list.begin(), list.end());
    std::sort(it->second.begin(), it->second.end());
    for (std::size_t i = 0; i < list.size(); ++i)
      for (std::size_t x = 0; x < list[i].size(); ++x) differ += std::abs(list[i][x] - it->second[i][x]) > 1e-6f;
  }
  EXPECT_EQ(differ, 0u);
}

// Geomorphs blend the file's tangents like the normals: at blend 0 every face slot live at the
// coarse level draws the coarse wedge's tangent, at blend 1 the fine level's own; in between unit
// length with a handedness of +-1.
TEST(Attributes, GeomorphBlendsTangentsLikeNormals) {
  Scene scene = load(augmented_testwuson());
  auto result = build_progressive_meshes(scene, BuildOptions{});
  ASSERT_TRUE(result) << result.error().message;
  const ProgressiveMesh& pm = result->domains[0];
  const std::vector<glm::vec4> own = wedge_tangents(pm);
  ASSERT_EQ(own.size(), pm.wedge_count());
  const std::size_t n = pm.vsplit_count(), coarse = n / 4;
  LodState lod(pm);
  Geomorph g(pm, lod, {0.3f});
  g.set_target(n);
  g.finish();
  ASSERT_TRUE(g.tangents() == own);
  g.set_blend(coarse, n, 0.0f);
  const LevelMesh a = level_mesh(pm, coarse), b = level_mesh(pm, n);
  std::size_t moved = 0;
  for (std::size_t p = 0; p < pm.primitives.size(); ++p) {
    const std::size_t f0 = pm.primitives[p].face_begin;
    for (std::size_t f = f0; f < f0 + a.active_faces[p]; ++f)
      for (int k = 0; k < 3; ++k) {
        const uint32_t wb = b.indices[3 * f + k], wa = a.indices[3 * f + k];
        ASSERT_TRUE(g.tangents()[wb] == own[wa]) << "slot " << f;
        moved += wb != wa;
      }
  }
  EXPECT_GT(moved, 100u);  // corners that the splits moved onto other wedges
  g.set_blend(coarse, n, 0.5f);
  for (const glm::vec4& t : g.tangents()) {
    ASSERT_NEAR(glm::length(glm::vec3(t)), 1.0f, 1e-4f);
    ASSERT_EQ(std::abs(t.w), 1.0f);
  }
  g.set_blend(coarse, n, 1.0f);
  EXPECT_TRUE(g.tangents() == own);
}

TEST(Attributes, RatioOutputKeepsEveryAttribute) {
  const std::string out = test::temp_path("testwuson_attributes.r25.glb");
  std::string log;
  ASSERT_EQ(pmbuild("-i '" + augmented_testwuson() + "' -o '" + out + "' --ratio 0.25", &log), 0) << log;
  expect_validator_clean(out);
  Scene s = load(out);
  ASSERT_EQ(s.primitives.size(), 1u);
  EXPECT_LT(s.primitives[0].indices.size(), 3u * 3732u / 3u);
  expect_attribute_relations(s.primitives[0], "--ratio 0.25");
  expect_texcoord1_found(out, s);
  expect_morph_kept(out);
}

TEST(Attributes, LodOutputsKeepEveryAttribute) {
  const std::string out = test::temp_path("testwuson_attributes.lods.glb");
  std::string log;
  ASSERT_EQ(pmbuild("-i '" + augmented_testwuson() + "' -o '" + out + "' --lods 0.5,0.1", &log), 0) << log;
  expect_validator_clean(out);
  // The LOD nodes are orphans, but the importer reads every mesh a node instances.
  Scene s = load(out);
  ASSERT_EQ(s.primitives.size(), 3u);  // the mesh and its two levels
  EXPECT_GT(s.primitives[1].indices.size(), s.primitives[2].indices.size());
  for (const Primitive& p : s.primitives) expect_attribute_relations(p, "--lods mesh " + std::to_string(p.mesh));
  expect_texcoord1_found(out, s);
  expect_morph_kept(out);
}

// Testwuson with 12 influences per vertex in JOINTS_0..2, made once per process.
const std::string& twelve_influence_testwuson() {
  static const std::string path = testwuson_made_by("add_influences.py", "testwuson_12_influences");
  return path;
}

// Vertices using an influence in a slot of the third set.
std::size_t third_set_users(const std::vector<WeightSet>& weights) {
  std::size_t n = 0;
  for (const WeightSet& w : weights) n += w[8] > 0.0f;
  return n;
}

// Every JOINTS_n/WEIGHTS_n set the input has: three sets are read, built (the domain's limit is
// 12), written in the container (format 2.2), --ratio and --lods outputs, and read back; the
// container's finest level poses like the input in the held-out frames, where the input cut to
// its 8 largest influences (renormalised) does not.
TEST(InfluenceSets, ThreeSetsSurviveEveryOutput) {
  const Scene in = load(twelve_influence_testwuson());
  ASSERT_EQ(in.primitives.size(), 1u);
  const Primitive& p = in.primitives[0];
  EXPECT_EQ(p.influence_sets, 3);
  EXPECT_TRUE(p.dropped.empty());
  EXPECT_GT(third_set_users(p.weights), p.positions.size() / 2);

  const int skin = p.skin;
  const std::vector<eval::EvalPose> frames = eval::held_out_frames(in, skin, 4);
  const eval::SkinnedMesh original = eval::domain_mesh(in, skin);
  eval::SkinnedMesh eight = original;  // add_influences.py sorts them, largest first
  for (WeightSet& w : eight.weights) {
    float sum = 0.0f;
    for (int k = 0; k < 8; ++k) sum += w[k];
    for (int k = 0; k < kMaxInfluences; ++k) w[k] = k < 8 ? w[k] / sum : 0.0f;
  }
  const double cut = eval::pose_error(original, eight, frames).mean_rms;

  const std::string container = test::temp_path("testwuson_12.pm.glb");
  std::string log;
  ASSERT_EQ(pmbuild("-i '" + twelve_influence_testwuson() + "' -o '" + container + "'", &log), 0) << log;
  expect_validator_clean(container);
  auto c = load_container(container);
  ASSERT_TRUE(c) << c.error().message;
  const ProgressiveMesh& pm = c->domains.at(0);
  EXPECT_EQ(pm.influence_sets, 3);
  EXPECT_GT(third_set_users(pm.weights), pm.wedge_count() / 2);
  LodState finest(pm);
  finest.set_level(pm.vsplit_count());
  const double kept = eval::pose_error(original, eval::level_mesh(pm, finest), frames).mean_rms;
  std::printf("12 influences, held-out frames: RMS/B %.2e at the container's finest level, %.2e cut to 8\n", kept, cut);
  EXPECT_LT(kept, 1e-6);
  EXPECT_GT(cut, 100 * kept + 1e-5);
  EXPECT_EQ(container_version(container), "2.3");  // more than 2 sets (2.2), and the builder's split costs (2.3)

  for (const std::string option : {"--ratio 0.25", "--lods 0.5"}) {
    SCOPED_TRACE(option);
    const std::string out = test::temp_path("testwuson_12.out.glb");
    ASSERT_EQ(pmbuild("-i '" + twelve_influence_testwuson() + "' -o '" + out + "' " + option, &log), 0) << log;
    expect_validator_clean(out);
    const Scene s = load(out);
    for (const Primitive& q : s.primitives) {
      EXPECT_EQ(q.influence_sets, 3) << "mesh " << q.mesh;
      EXPECT_GT(third_set_users(q.weights), q.positions.size() / 2) << "mesh " << q.mesh;
    }
  }
}

// A static mesh with two morph targets (POSITION, NORMAL, TANGENT deltas) and a weights clip, as
// Khronos ships it: trained on its rest shape and each target, every output validator-clean
// with both targets, the mesh weights and the weights animation kept.
TEST(MorphPoses, StaticMorphCubeFromTheSampleModels) {
  const std::string in = test::assimp_file("glTF2/glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf");
  for (const std::string option : {"", "--ratio 0.5", "--lods 0.5"}) {
    SCOPED_TRACE(option);
    const std::string out = test::temp_path("morph_cube.glb");
    std::string log;
    ASSERT_EQ(pmbuild("-i '" + in + "' -o '" + out + "' " + option, &log), 0) << log;
    EXPECT_NE(log.find("3 poses (bind + 2 morph targets = 3 poses)"), std::string::npos) << log;
    expect_validator_clean(out);
    Scene s = load(out);
    for (const Primitive& p : s.primitives) {
      std::size_t deltas = 0;
      for (const VertexAttribute& a : p.attributes) deltas += a.target >= 0;
      EXPECT_EQ(deltas, 6u) << "mesh " << p.mesh;  // 2 targets x POSITION, NORMAL, TANGENT
    }
    EXPECT_FALSE(s.clips.empty());
    EXPECT_FALSE(s.clips[0].weight_channels.empty());
    EXPECT_EQ(s.nodes[s.primitives[0].node].weights.size(), 2u);
  }
}

// The same scene built with no morph information: no weight channels, no morph training pose.
Expected<BuildResult> build_without_morph_information(const Scene& scene) {
  Scene blind = scene;
  for (Clip& c : blind.clips) c.weight_channels.clear();
  BuildOptions no_morphs;
  no_morphs.poses.morphs = false;
  return build_progressive_meshes(blind, no_morphs);
}

// Mean RMS/B between the input and `pm` at `triangles` over held-out swell weights in the bind
// skeleton (the swell clip's training frames sit at weights (i + 0.5) / 8).
double held_out_morph_error(const Scene& scene, const ProgressiveMesh& pm, std::size_t triangles) {
  const Primitive& src = scene.primitives.at(0);
  const VertexAttribute& delta = src.attributes.at(3);
  const VertexAttribute* pm_delta = nullptr;
  for (const VertexAttribute& a : pm.attributes)
    if (a.target == 0 && a.name == "POSITION") pm_delta = &a;
  EXPECT_NE(pm_delta, nullptr);
  if (!pm_delta) return 0.0;
  const LevelMesh lm = level_mesh(pm, level_for_triangles(pm, triangles));
  double sum = 0.0;
  const std::vector<float> held_out = {0.2f, 0.45f, 0.7f, 1.0f};
  for (float w : held_out) {
    eval::TriangleMesh original, simplified;
    for (std::size_t v = 0; v < src.positions.size(); ++v)
      original.positions.push_back(src.positions[v] + w * glm::vec3(delta.values[3 * v], delta.values[3 * v + 1], delta.values[3 * v + 2]));
    original.indices = src.indices;
    for (std::size_t v = 0; v < pm.positions.size(); ++v)
      simplified.positions.push_back(pm.positions[v] + w * glm::vec3(pm_delta->values[3 * v], pm_delta->values[3 * v + 1],
                                                                     pm_delta->values[3 * v + 2]));
    simplified.indices.assign(lm.indices.begin(), lm.indices.begin() + 3 * long(lm.active_faces[0]));
    sum += eval::surface_error(original, simplified, 10000).rms;
  }
  return sum / double(held_out.size());
}

// Trained with the morph pose and the swell clip's frames (their morph weights applied) against
// trained with no morph information at all (the same scene without weight channels, no morph
// poses): the morph-aware simplification keeps the swell better at 25% and 10% of the triangles.
TEST(MorphPoses, LowerTheErrorInHeldOutMorphFrames) {
  const Scene scene = load(augmented_testwuson());
  auto with = build_progressive_meshes(scene, BuildOptions{});
  ASSERT_TRUE(with) << with.error().message;
  int morph_poses = 0;
  for (const PoseSpec& p : with->poses) morph_poses += p.kind == PoseSpec::Kind::kMorph;
  EXPECT_EQ(morph_poses, 1);
  EXPECT_NE(describe_poses(scene, with->poses).find("1 morph target"), std::string::npos);

  auto without = build_without_morph_information(scene);
  ASSERT_TRUE(without) << without.error().message;
  ASSERT_LT(without->poses.size(), with->poses.size());

  for (std::size_t triangles : {std::size_t(3732 / 4), std::size_t(3732 / 10)}) {
    const double e_with = held_out_morph_error(scene, with->domains[0], triangles);
    const double e_without = held_out_morph_error(scene, without->domains[0], triangles);
    std::printf("held-out swell frames at %zu triangles: RMS/B %.3e with morph poses, %.3e without\n", triangles, e_with,
                e_without);
    EXPECT_LT(e_with, e_without) << triangles << " triangles";
  }
}

// The generated hand's "fist" target, a corrective shape its clench clip drives with the joints
// (fingers half curled, weight 0 -> 1 -> 0): trained with the morph pose and the clench frames'
// weights against the same hand with no morph information (no weight channels, no morph pose),
// pmeval's measure on the held-out clench frames (weights applied, then skinning) is lower at 25%
// and 10% of the triangles.
TEST(MorphPoses, HandFistLowersTheErrorInHeldOutClenchFrames) {
  const Scene scene = load(test::asset("hand.glb"));
  auto with = build_progressive_meshes(scene, BuildOptions{});
  ASSERT_TRUE(with) << with.error().message;
  EXPECT_NE(describe_poses(scene, with->poses).find("3 clips + 6 extremes (15 deg) + 1 morph target"), std::string::npos)
      << describe_poses(scene, with->poses);

  auto without = build_without_morph_information(scene);
  ASSERT_TRUE(without) << without.error().message;
  ASSERT_EQ(without->poses.size() + 1, with->poses.size());

  const int skin = scene.primitives[0].skin;
  const eval::SkinnedMesh original = eval::domain_mesh(scene, skin);
  ASSERT_EQ(original.targets.size(), 1u);
  std::vector<eval::EvalPose> clench;
  for (eval::EvalPose& p : eval::held_out_frames(scene, skin))
    if (p.label.rfind("clench@", 0) == 0) clench.push_back(std::move(p));
  ASSERT_EQ(clench.size(), 10u);
  EXPECT_GT(clench[4].morph.at(0).at(0), 0.9f);  // (4 + 1/4) / 10 of the clip: near the full fist

  for (double fraction : {0.25, 0.1}) {
    double e[2];
    for (int k = 0; k < 2; ++k) {
      const ProgressiveMesh& pm = (k == 0 ? with : without)->domains.at(0);
      LodState state(pm);
      state.set_level(eval::level_for_fraction(pm, fraction));
      const eval::SkinnedMesh level = eval::level_mesh(pm, state);
      ASSERT_EQ(level.targets.size(), 1u);
      e[k] = eval::pose_error(original, level, clench).mean_rms;
    }
    std::printf("hand, held-out clench frames at %.0f%%: RMS/B %.3e with morph poses, %.3e without\n", 100 * fraction,
                e[0], e[1]);
    EXPECT_LT(e[0], e[1]) << fraction;
  }
}

// pmeval's poses apply morph weights: the swell clip's held-out frames carry their weights, and
// posing applies them before skinning, so a mesh without the target scores an error there.
TEST(MorphPoses, EvaluationPosesApplyMorphWeights) {
  const Scene scene = load(augmented_testwuson());
  const int skin = scene.primitives[0].skin;
  const eval::SkinnedMesh mesh = eval::domain_mesh(scene, skin);
  ASSERT_EQ(mesh.targets.size(), 1u);
  const eval::TriangleMesh swollen = eval::pose(mesh, {}, eval::MorphWeights{{1.0f}});
  const VertexAttribute& delta = scene.primitives[0].attributes.at(3);
  for (std::size_t v = 0; v < mesh.positions.size(); v += 97)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(swollen.positions[v][c], mesh.positions[v][c] + delta.values[3 * v + c]);

  std::vector<eval::EvalPose> swell;
  for (eval::EvalPose& p : eval::held_out_frames(scene, skin))
    if (p.label.rfind("swell@", 0) == 0) swell.push_back(std::move(p));
  ASSERT_EQ(swell.size(), 10u);
  EXPECT_FLOAT_EQ(swell[3].morph.at(0).at(0), 0.325f);  // (3 + 1/4) / 10 of a 0 -> 1 ramp over 1 s
  eval::SkinnedMesh unmorphed = mesh;
  unmorphed.targets.clear();
  EXPECT_LT(eval::pose_error(mesh, mesh, swell).mean_rms, 1e-9);
  EXPECT_GT(eval::pose_error(mesh, unmorphed, swell).mean_rms, 1e-3);
}

}  // namespace
}  // namespace pm
