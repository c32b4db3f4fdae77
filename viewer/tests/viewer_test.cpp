// Rendering tests through OSMesa (headless, run by ctest): the same GL pipeline as pmview.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <thread>

#include <stb_image.h>

#include "app.h"
#include "gltf_text.h"
#include "environment.h"
#include "overlays.h"
#include "pm/cameras.h"
#include "pm/materials.h"
#include "eval/posing.h"
#include "pm/gltf_import.h"
#include "pm/poses.h"
#include "pm/skeleton.h"

namespace pmview {
namespace {

constexpr int kW = 320, kH = 320;

std::string tmp(const std::string& name) {
  std::filesystem::create_directories(PM_TEST_TMP);
  return std::string(PM_TEST_TMP) + "/" + name;
}

// `input` built into tmp(`name`) with pmbuild (which writes it whole or not at all, so parallel
// test processes building the same file never read half of it).
std::string built_container(const std::string& input, const std::string& name) {
  const std::string out = tmp(name);
  const std::string cmd = std::string(PMBUILD) + " -i " + input + " -o " + out + " > /dev/null";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("pmbuild failed: " + cmd);
  return out;
}

// The hand asset's container, built once per process.
const std::string& hand_container() {
  static const std::string path = built_container(std::string(PM_SOURCE_DIR) + "/assets/hand.glb", "hand_pm.glb");
  return path;
}

struct Gl {
  std::unique_ptr<GlContext> ctx;
  Renderer r;
};

Gl& gl() {
  static std::unique_ptr<Gl> g;
  if (!g) {
    auto x = std::make_unique<Gl>();
    std::string e;
    x->ctx = create_osmesa_context(kW, kH, &e);
    if (!x->ctx) throw std::runtime_error(e);
    if (!x->r.init(*x->ctx, &e)) throw std::runtime_error(e);
    g = std::move(x);
  }
  return *g;
}

std::unique_ptr<ViewModel> load(const std::string& path, float geomorph = 0.0f) {
  std::string e;
  auto m = load_model(path, geomorph, &e);
  if (!m) throw std::runtime_error(e);
  return m;
}

// The finest level, drawn without a geomorph blend.
void show_finest(ViewModel& m) {
  LodSettings full;
  full.mode = LodMode::kFull;
  full.geomorph = false;
  m.update_lod(full, 1.0f, 0.0f);
}

Camera camera_for(const ViewModel& m, float radii = 2.2f) {
  Camera c;
  c.target = m.center();
  c.distance = radii * m.radius();
  c.yaw = 0.6f;
  c.pitch = 0.3f;
  return c;
}

std::vector<uint8_t> render(ViewModel& m, const Camera& c, Shading s) {
  Renderer& r = gl().r;
  r.upload(m);
  DrawOptions o;
  o.shading = s;
  o.color = glm::vec4(1);
  o.background = glm::vec4(0, 0, 0, 1);
  r.draw(c, o, kW, kH);
  return r.read_pixels(kW, kH);
}

// Fraction of pixels whose colour differs by more than `tol` in any channel.
double differing(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b, int tol = 8) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size(); i += 4)
    for (int k = 0; k < 3; ++k)
      if (std::abs(int(a[i + k]) - int(b[i + k])) > tol) {
        ++n;
        break;
      }
  return double(n) / double(a.size() / 4);
}

std::size_t covered(const std::vector<uint8_t>& a) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size(); i += 4) n += a[i] > 0;
  return n;
}

// |A and B| / |A or B| of two silhouettes.
double overlap(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  std::size_t both = 0, any = 0;
  for (std::size_t i = 0; i < a.size(); i += 4) {
    bool x = a[i] > 0, y = b[i] > 0;
    both += x && y;
    any += x || y;
  }
  return any ? double(both) / double(any) : 1.0;
}

void pose_mid_clip(ViewModel& m, int clip = 0) {
  const pm::Clip& c = m.scene().clips.at(std::size_t(clip));
  m.set_pose(clip, 0.5f * (c.start + c.end));
}

TEST(Viewer, OsMesaGivesACoreContextAndTheShadersCompile) {
  EXPECT_NO_THROW(gl());
}

TEST(Viewer, FinestLevelRendersLikeTheInputModel) {
  auto pmm = load(hand_container());
  auto input = load(std::string(PM_SOURCE_DIR) + "/assets/hand.glb");
  ASSERT_FALSE(pmm->domains().empty());
  ASSERT_TRUE(input->domains().empty());
  show_finest(*pmm);
  ASSERT_EQ(pmm->triangles(), input->triangles());
  for (int posed = 0; posed < 2; ++posed) {
    if (posed) {
      pose_mid_clip(*pmm);
      pose_mid_clip(*input);
    }
    Camera c = camera_for(*input);
    auto a = render(*pmm, c, Shading::kShaded);
    auto b = render(*input, c, Shading::kShaded);
    ASSERT_GT(covered(b), std::size_t(kW * kH / 20)) << "the model should fill part of the frame";
    double d = differing(a, b);
    std::printf("finest vs input (%s): %.4f%% pixels differ\n", posed ? "mid clip" : "rest", 100 * d);
    EXPECT_LE(d, 0.001);
  }
}

// A frame posed on the CPU (eval::pose) as a static model of one primitive: the reference the
// GPU path is compared with.
ViewModel cpu_posed_model(const pm::Scene& s, const pm::eval::TriangleMesh& posed,
                          std::vector<glm::vec3> normals = {}) {
  pm::Scene cpu = s;
  cpu.primitives.resize(1);
  pm::Primitive& p = cpu.primitives[0];
  p.positions = posed.positions;
  p.indices = posed.indices;
  p.normals = std::move(normals);
  p.joints.clear();
  p.weights.clear();
  p.attributes.clear();
  p.influence_sets = 0;
  p.skin = -1;
  p.node = -1;
  return ViewModel(std::move(cpu));
}

TEST(Viewer, GpuSkinningMatchesCpuSkinning) {
  auto m = load(std::string(PM_SOURCE_DIR) + "/assets/hand.glb");
  pose_mid_clip(*m);
  Camera c = camera_for(*m);
  auto gpu = render(*m, c, Shading::kFacets);
  // The same frame skinned on the CPU (eval::pose) and drawn as a static mesh.
  pm::Scene s = m->scene();
  const int skin = s.primitives[0].skin;
  auto J = m->palette(skin);
  pm::eval::SkinnedMesh mesh = pm::eval::domain_mesh(s, skin);
  pm::eval::TriangleMesh posed = pm::eval::pose(mesh, J);
  ViewModel cm = cpu_posed_model(s, posed);
  auto ref = render(cm, c, Shading::kFacets);
  double d = differing(gpu, ref, 12);
  std::printf("GPU vs CPU skinning: %.4f%% pixels differ\n", 100 * d);
  EXPECT_LE(d, 0.002);
  EXPECT_GT(covered(gpu), std::size_t(kW * kH / 20));
}

// Testwuson rewritten by scripts/`script` (extra attributes, influences, morph targets) and built
// into a container; its path.
std::string testwuson_container(const std::string& script, const std::string& name) {
  const std::string input = tmp(name + ".glb"), container = tmp(name + ".pm.glb");
  const std::string cmd = "python3 " + std::string(PM_SOURCE_DIR) + "/scripts/" + script + " " + PM_TEST_MODELS +
                          "/Testwuson.glb " + input + " > /dev/null && " + PMBUILD + " -q -i " + input + " -o " +
                          container + " > /dev/null";
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("failed: " + cmd);
  return container;
}

// Every JOINTS_n/WEIGHTS_n set on the GPU: Testwuson with 12 influences per vertex in three sets
// (scripts/add_influences.py), its container at the finest level mid clip, against eval::pose
// with all 12; the CPU frame skinned with the 8 largest (renormalised) differs.
TEST(Viewer, GpuSkinningUsesEveryInfluenceSet) {
  auto m = load(testwuson_container("add_influences.py", "testwuson_12"));
  show_finest(*m);
  pose_mid_clip(*m);
  Camera c = camera_for(*m);
  auto gpu = render(*m, c, Shading::kFacets);
  const pm::Scene& s = m->scene();
  const int skin = s.primitives.at(0).skin;
  ASSERT_EQ(s.primitives[0].influence_sets, 3);
  pm::eval::SkinnedMesh mesh = pm::eval::domain_mesh(s, skin);
  ViewModel all = cpu_posed_model(s, pm::eval::pose(mesh, m->palette(skin)));
  for (pm::WeightSet& w : mesh.weights) {  // the container's influences are sorted, largest first
    float sum = 0.0f;
    for (int k = 0; k < 8; ++k) sum += w[k];
    for (int k = 0; k < pm::kMaxInfluences; ++k) w[k] = k < 8 ? w[k] / sum : 0.0f;
  }
  ViewModel eight = cpu_posed_model(s, pm::eval::pose(mesh, m->palette(skin)));
  const double d = differing(gpu, render(all, c, Shading::kFacets), 12);
  const double cut = differing(gpu, render(eight, c, Shading::kFacets), 12);
  std::printf("GPU vs CPU, 12 influences: %.4f%% pixels differ (%.2f%% against the 8 largest)\n", 100 * d, 100 * cut);
  EXPECT_LE(d, 0.002);
  EXPECT_GT(cut, 0.005);
}

// Morph targets on the GPU (morph, then skin) against the CPU path (eval::pose with the same
// weights): Testwuson with a swell target (scripts/add_attributes.py), its container at the
// finest level, the swell clip's last frame (weight 1).
TEST(Viewer, GpuMorphTargetsMatchCpuMorphTargets) {
  auto m = load(testwuson_container("add_attributes.py", "testwuson_morph"));
  show_finest(*m);
  const int swell = find_clip(m->scene(), "swell");
  ASSERT_GE(swell, 0);
  m->set_pose(swell, 1.0f);
  const int node = m->scene().primitives[0].node;
  ASSERT_EQ(m->morph_weights(node), std::vector<float>{1.0f});
  Camera c = camera_for(*m);
  auto gpu = render(*m, c, Shading::kFacets);
  m->set_morph_weights(node, {0.0f});
  auto unmorphed = render(*m, c, Shading::kFacets);

  pm::Scene s = m->scene();
  const int skin = s.primitives[0].skin;
  pm::eval::SkinnedMesh mesh = pm::eval::domain_mesh(s, skin);
  pm::eval::MorphWeights weights(std::size_t(s.primitives[0].mesh) + 1);
  weights.back() = {1.0f};
  pm::eval::TriangleMesh posed = pm::eval::pose(mesh, m->palette(skin), weights);
  ViewModel cm = cpu_posed_model(s, posed);
  auto ref = render(cm, c, Shading::kFacets);
  const double d = differing(gpu, ref, 12), moved = differing(unmorphed, ref, 12);
  std::printf("GPU vs CPU morph targets: %.4f%% pixels differ (%.2f%% without the morph)\n", 100 * d, 100 * moved);
  EXPECT_LE(d, 0.002);
  EXPECT_GT(moved, 0.02);  // the swell is visible: the comparison can fail
}

// NORMAL morph deltas on the GPU: the hand's "fist" target (POSITION and NORMAL deltas) at weight 1
// in the clench clip's middle frame, smooth-shaded, against the CPU path: positions by eval::pose,
// normals n + w dn carried by the skinning matrix's 3x3, as skin.vert does. The CPU frame with the
// normals left undeltaed differs, so the comparison sees them.
TEST(Viewer, GpuMorphNormalsMatchCpuMorphNormals) {
  auto m = load(hand_container());
  show_finest(*m);
  const int clench = find_clip(m->scene(), "clench");
  ASSERT_GE(clench, 0);
  m->set_pose(clench, 1.0f);
  const pm::Primitive& p = m->scene().primitives.at(0);
  ASSERT_EQ(m->morph_weights(p.node), std::vector<float>{1.0f});
  Camera c = camera_for(*m);
  c.yaw = 0.3f;  // towards the palm, where the fist's shape sits
  auto gpu = render(*m, c, Shading::kShaded);

  const pm::Scene& s = m->scene();
  const std::vector<glm::mat4> palette = m->palette(p.skin);
  pm::eval::MorphWeights weights(std::size_t(p.mesh) + 1);
  weights.back() = {1.0f};
  const pm::eval::TriangleMesh posed = pm::eval::pose(pm::eval::domain_mesh(s, p.skin), palette, weights);
  const pm::VertexAttribute* dn = nullptr;
  for (const pm::VertexAttribute& a : p.attributes)
    if (a.target == 0 && a.name == "NORMAL") dn = &a;
  ASSERT_NE(dn, nullptr);
  ASSERT_EQ(posed.positions.size(), p.normals.size());
  std::vector<glm::vec3> morphed(p.normals.size()), plain(p.normals.size());
  for (std::size_t v = 0; v < p.normals.size(); ++v) {
    glm::mat4 skin(0.0f);
    for (int k = 0; k < pm::kMaxInfluences; ++k)
      if (p.weights[v][k] != 0.0f) skin += p.weights[v][k] * palette[p.joints[v][k]];
    const glm::vec3 delta(dn->values[3 * v], dn->values[3 * v + 1], dn->values[3 * v + 2]);
    morphed[v] = glm::mat3(skin) * (p.normals[v] + delta);
    plain[v] = glm::mat3(skin) * p.normals[v];
  }
  ViewModel with = cpu_posed_model(s, posed, morphed), without = cpu_posed_model(s, posed, plain);
  const double d = differing(gpu, render(with, c, Shading::kShaded), 12);
  const double moved = differing(gpu, render(without, c, Shading::kShaded), 12);
  std::printf("GPU vs CPU morph normals: %.4f%% pixels differ (%.2f%% without the NORMAL deltas)\n", 100 * d, 100 * moved);
  EXPECT_LE(d, 0.002);
  EXPECT_GT(moved, 0.005);
}

TEST(Viewer, SilhouetteOverlapRisesWithLevel) {
  auto m = load(hand_container());
  pose_mid_clip(*m);
  Camera c = camera_for(*m);
  LodSettings lod;
  lod.mode = LodMode::kFull;
  lod.geomorph = false;
  m->update_lod(lod, 1, 0);
  auto full = render(*m, c, Shading::kSilhouette);
  const std::size_t n = m->domains()[0].pm->vsplit_count();
  double prev_bound = 0;
  for (double f : {0.0, 0.02, 0.05, 0.1, 0.25, 0.5, 1.0}) {
    lod.mode = LodMode::kLevel;
    lod.value = std::size_t(f * double(n));
    m->update_lod(lod, 1, 0);
    double o = overlap(render(*m, c, Shading::kSilhouette), full);
    // The bound rises with the level: 0.35 at the base mesh (23 triangles), 0.995 at the finest.
    double bound = 0.35 + 0.645 * std::pow(f, 0.25);
    std::printf("level %zu (%zu triangles): silhouette overlap %.4f (bound %.4f)\n", lod.value, m->triangles(), o, bound);
    EXPECT_GE(o, bound) << "level " << lod.value;
    EXPECT_GE(bound, prev_bound);
    prev_bound = bound;
  }
}

TEST(Viewer, LiveGpuIndexBufferMatchesReconstruction) {
  auto m = load(hand_container());
  Renderer& r = gl().r;
  r.upload(*m);
  DomainView& d = m->domains()[0];
  const pm::ProgressiveMesh& pm = *d.pm;
  std::mt19937 rng(5);
  for (int step = 0; step < 120; ++step) {
    switch (rng() % 3) {
      case 0: d.lod->refine(rng() % 300); break;
      case 1: d.lod->coarsen(rng() % 300); break;
      default: d.lod->set_level(rng() % (pm.vsplit_count() + 1)); break;
    }
    r.sync();
    if (step % 6) continue;
    std::vector<uint32_t> gpu = r.read_indices(0);
    pm::LevelMesh ref = pm::level_mesh(pm, d.lod->level());
    for (std::size_t p = 0; p < pm.primitives.size(); ++p) {
      ASSERT_EQ(d.lod->active_faces(p), ref.active_faces[p]);
      std::size_t b = 3 * pm.primitives[p].face_begin, e = b + 3 * ref.active_faces[p];
      ASSERT_TRUE(std::equal(gpu.begin() + b, gpu.begin() + e, ref.indices.begin() + b)) << "step " << step << " level " << d.lod->level();
    }
  }
}

// Blend 0 draws the coarse level and blend 1 the fine one, in `m`'s pose (morph weights included).
void expect_geomorph_ends(ViewModel& m, const char* what) {
  Camera c = camera_for(m);
  DomainView& d = m.domains()[0];
  const std::size_t n = d.pm->vsplit_count(), coarse = n / 10;
  LodSettings lod;
  lod.mode = LodMode::kLevel;
  lod.geomorph = false;
  lod.value = coarse;
  m.update_lod(lod, 1, 0);
  auto img_coarse = render(m, c, Shading::kFacets);
  lod.value = n;
  m.update_lod(lod, 1, 0);
  auto img_fine = render(m, c, Shading::kFacets);
  d.morph->set_blend(coarse, n, 0.0f);
  auto blend0 = render(m, c, Shading::kFacets);
  d.morph->set_blend(coarse, n, 1.0f);
  auto blend1 = render(m, c, Shading::kFacets);
  // Back to blend 0 through Renderer::sync, as a running viewer updates the arrays (no upload).
  d.morph->set_blend(coarse, n, 0.0f);
  Renderer& r = gl().r;
  r.sync();
  DrawOptions o;
  o.shading = Shading::kFacets;
  o.color = glm::vec4(1);
  o.background = glm::vec4(0, 0, 0, 1);
  r.draw(c, o, kW, kH);
  const double ds = differing(r.read_pixels(kW, kH), img_coarse);
  double d0 = differing(blend0, img_coarse), d1 = differing(blend1, img_fine), dcf = differing(img_coarse, img_fine);
  std::printf("%s: geomorph blend 0 vs coarse %.4f%% (synced %.4f%%), blend 1 vs fine %.4f%% (coarse vs fine %.3f%%)\n", what,
              100 * d0, 100 * ds, 100 * d1, 100 * dcf);
  EXPECT_LE(d0, 0.001) << what;
  EXPECT_LE(ds, 0.001) << what;
  EXPECT_EQ(d1, 0.0) << what;
  EXPECT_GT(dcf, 0.01) << what;  // the two levels do look different
}

TEST(Viewer, GeomorphEndsRenderAsCoarseAndFine) {
  auto m = load(hand_container(), 0.3f);
  pose_mid_clip(*m);
  expect_geomorph_ends(*m, "first clip");
  // Mid-clench the fist morph target is at weight 1: its deltas blend with the wedges.
  const int clench = find_clip(m->scene(), "clench");
  ASSERT_GE(clench, 0);
  pose_mid_clip(*m, clench);
  const int node = m->scene().primitives.at(0).node;
  ASSERT_FALSE(m->morph_weights(node).empty());
  ASSERT_GT(m->morph_weights(node)[0], 0.99f);
  expect_geomorph_ends(*m, "mid-clench, fist applied");
}

// pmview's stdout and stderr together, and its exit status.
int pmview_output(const std::string& args, std::string* out) {
  const std::string file = tmp("pmview_output_" + std::to_string(::getpid()) + ".txt");
  const int status = std::system((std::string(PMVIEW) + " " + args + " > " + file + " 2>&1").c_str());
  std::ifstream in(file);
  *out = std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The options as a user meets them: one line for a mistake, clips by any case and listed when
// one is unknown, a level past the finest said so, the last frame always shot, and a summary
// whose times leave frame 0's warm-up out.
TEST(Viewer, OptionsAsUsersExpect) {
  std::string out;
  EXPECT_EQ(pmview_output("--bogus " + hand_container(), &out), 1);
  EXPECT_EQ(out, "pmview: Unrecognized option: --bogus (pmview --help lists the options)\n");
  EXPECT_EQ(pmview_output("--list-clips " + hand_container(), &out), 0);
  EXPECT_NE(out.find("\tclench\t"), std::string::npos) << out;
  EXPECT_EQ(pmview_output("--headless --frames 1 --size 64x64 --clip CLENCH " + hand_container(), &out), 0) << out;
  EXPECT_EQ(pmview_output("--headless --frames 1 --size 64x64 --clip nope " + hand_container(), &out), 1);
  EXPECT_NE(out.find("no clip named 'nope' ('"), std::string::npos) << out;
  EXPECT_NE(out.find("'clench' ("), std::string::npos) << out;
  EXPECT_EQ(pmview_output("--headless --frames 2 --size 64x64 --lod level:99999 " + hand_container(), &out), 0) << out;
  EXPECT_NE(out.find("--lod level:99999 is past the finest level"), std::string::npos) << out;
  EXPECT_NE(out.find("median over frames 1-1"), std::string::npos) << out;
  const std::string shots = tmp("every_%d.png");
  for (int f : {0, 3, 4}) std::filesystem::remove(tmp("every_" + std::to_string(f) + ".png"));
  EXPECT_EQ(pmview_output("--headless --frames 5 --size 64x64 --every 3 --screenshot " + shots + " " + hand_container(), &out), 0);
  for (int f : {0, 3, 4}) EXPECT_TRUE(std::filesystem::exists(tmp("every_" + std::to_string(f) + ".png"))) << "frame " << f;
  EXPECT_FALSE(std::filesystem::exists(tmp("every_1.png")));
}

TEST(Viewer, DistanceSweepCaptureTrianglesFall) {
  std::string csv = tmp("sweep.csv"), png = tmp("sweep.png");
  std::string cmd = std::string(PMVIEW) + " --headless " + hand_container() + " --frames 40 --distance 1.5:60 --size 320x240 --capture " +
                    csv + " --screenshot " + png;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "frame,time,distance_radii,distance_world,level,triangles,vsplits,lod_ms,draw_ms,draw_wall_ms,morphing,bytes");
  std::vector<double> tris, dist;
  const float radius = load(hand_container())->clip_sphere(0).radius;  // --distance is in radii of the clip's sphere
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string f;
    std::vector<double> v;
    while (std::getline(ss, f, ',')) v.push_back(std::stod(f));
    ASSERT_EQ(v.size(), 12u);
    EXPECT_EQ(v[11], double(std::filesystem::file_size(hand_container())));  // not streaming: the whole file
    dist.push_back(v[3]);
    tris.push_back(v[5]);
    EXPECT_NEAR(v[3], v[2] * radius, 1e-3 * v[3]);  // world = radii x the radius
    EXPECT_GE(v[8], 0.0);
    EXPECT_GT(v[9], 0.0);
  }
  ASSERT_EQ(tris.size(), 40u);
  for (std::size_t i = 1; i < tris.size(); ++i) {
    EXPECT_GT(dist[i], dist[i - 1]);
    EXPECT_LE(tris[i], tris[i - 1]) << "frame " << i;
  }
  EXPECT_LT(tris.back(), 0.2 * tris.front());
  EXPECT_TRUE(std::filesystem::file_size(png) > 1000);
}

// ---------------------------------------------------------------------------------------------
// Materials: golden images (filament's practice). Each test renders a model headless with its
// glTF materials and compares the frame with a committed reference (tests/data/golden); set
// PMVIEW_UPDATE_GOLDEN=1 to rewrite the references after a deliberate change (and look at them).
// Tolerance: at most 1% of the pixels may differ by more than 16 levels in a channel.
// The references were rewritten when the built-in environment (image-based light from a sky, a
// sun) and Khronos PBR Neutral with the sRGB curve replaced the camera key light, the hemisphere
// light and Reinhard with gamma 2.2; EnvironmentLightingGolden checks that a stop of exposure,
// another tone map or the sun turned away would fail the comparison.

const std::string kAssimp = "/usr/share/assimp/models/glTF2/";

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}


std::vector<uint8_t> render_material(ViewModel& m, const Camera& c, const DrawOptions& o = {}) {  // kMaterial, the default
  Renderer& r = gl().r;
  r.upload(m);
  r.draw(c, o, kW, kH);
  return r.read_pixels(kW, kH);
}

// The fraction of pixels of `px` that differ from golden image `name` by more than 16 levels in
// a channel; -1 without the reference.
double golden_difference(const std::string& name, const std::vector<uint8_t>& px) {
  const std::string ref = std::string(PM_SOURCE_DIR) + "/tests/data/golden/" + name + ".png";
  int w = 0, h = 0, n = 0;
  stbi_uc* data = stbi_load(ref.c_str(), &w, &h, &n, 4);
  if (!data) return -1;
  std::vector<uint8_t> want(data, data + std::size_t(w) * std::size_t(h) * 4);
  stbi_image_free(data);
  if (w != kW || h != kH) return 1;
  return differing(px, want, 16);
}

void expect_golden(const std::string& name, const std::vector<uint8_t>& px) {
  const std::string ref = std::string(PM_SOURCE_DIR) + "/tests/data/golden/" + name + ".png";
  const std::string out = tmp(name + ".png");
  ASSERT_TRUE(write_png(out, kW, kH, px));
  if (std::getenv("PMVIEW_UPDATE_GOLDEN")) {
    std::filesystem::create_directories(std::filesystem::path(ref).parent_path());
    ASSERT_TRUE(write_png(ref, kW, kH, px));
  }
  const double d = golden_difference(name, px);
  ASSERT_GE(d, 0.0) << "no reference " << ref << " (PMVIEW_UPDATE_GOLDEN=1 writes it)";
  std::printf("%s: %.3f%% pixels differ from %s (this frame: %s)\n", name.c_str(), 100 * d, ref.c_str(), out.c_str());
  EXPECT_LE(d, 0.01);
}

// Fraction of pixels whose colour is near `rgb` (within tol per channel).
double colour_share(const std::vector<uint8_t>& px, glm::ivec3 rgb, int tol) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < px.size(); i += 4)
    n += std::abs(px[i] - rgb.r) <= tol && std::abs(px[i + 1] - rgb.g) <= tol && std::abs(px[i + 2] - rgb.b) <= tol;
  return double(n) / double(px.size() / 4);
}

const std::string& fox_container() {
  static const std::string path = built_container(std::string(PM_TEST_MODELS) + "/Fox.glb", "fox_pm.glb");
  return path;
}

TEST(Materials, SceneMaterialsReadFactorsTexturesAndTransforms) {
  auto cc = pm::load_scene(kAssimp + "ClearCoat-glTF/ClearCoatTest.gltf");
  ASSERT_TRUE(cc) << cc.error().message;
  pm::SceneMaterials m = pm::scene_materials(*cc);
  ASSERT_EQ(m.materials.size(), 19u);
  ASSERT_EQ(m.images.size(), 6u);
  int jpeg = 0, normal_maps = 0;
  for (const pm::EncodedImage& im : m.images) {
    int w = 0, h = 0, n = 0;
    EXPECT_TRUE(stbi_info_from_memory(im.bytes.data(), int(im.bytes.size()), &w, &h, &n)) << im.name;  // external PNG and JPEG
    jpeg += im.bytes.size() > 2 && im.bytes[0] == 0xff && im.bytes[1] == 0xd8;  // JPEG's SOI marker
  }
  for (const pm::Material& x : m.materials) normal_maps += x.normal_texture.present();
  EXPECT_EQ(jpeg, 1);
  EXPECT_GE(normal_maps, 4);
  EXPECT_TRUE(m.materials[8].metallic_roughness_texture.present());  // RoughVariations_Coating

  auto fox = pm::load_container(fox_container());
  ASSERT_TRUE(fox) << fox.error().message;
  pm::SceneMaterials f = pm::scene_materials(fox->scene);  // the container keeps the material and its image
  ASSERT_EQ(f.materials.size(), 1u);
  EXPECT_TRUE(f.materials[0].base_color_texture.present());
  EXPECT_TRUE(f.materials[0].double_sided);
  EXPECT_NEAR(f.materials[0].roughness, 0.8586f, 1e-3f);
  EXPECT_GT(f.images.at(0).bytes.size(), 1000u);  // embedded in the binary chunk

  auto tt = pm::load_scene(kAssimp + "textureTransform/TextureTransformTest.gltf");
  ASSERT_TRUE(tt) << tt.error().message;
  int transformed = 0;
  for (const pm::Material& x : pm::scene_materials(*tt).materials) transformed += x.base_color_texture.transform != glm::mat3(1.0f);
  EXPECT_GE(transformed, 6);
}

TEST(Materials, FoxTextureGolden) {
  auto m = load(fox_container());
  show_finest(*m);
  pose_mid_clip(*m);
  auto px = render_material(*m, camera_for(*m, 2.8f));
  // The texture's orange fur and white chest, not the flat grey of no material.
  int orange = 0;
  // (PBR Neutral keeps the texture's own dark orange: red above 120, not the old curve's 150.)
  for (std::size_t i = 0; i < px.size(); i += 4) orange += px[i] > 120 && px[i] > px[i + 1] + 40 && px[i + 1] > px[i + 2] + 20;
  EXPECT_GT(orange, kW * kH / 100);
  expect_golden("fox_material", px);
}

TEST(Materials, ClearCoatMultiMaterialGolden) {
  // 19 materials: factors, external PNG and JPEG textures, normal and metallic-roughness maps.
  auto m = load(kAssimp + "ClearCoat-glTF/ClearCoatTest.gltf");
  Camera c = camera_for(*m, 2.2f);
  c.yaw = 0.0f;
  c.pitch = 0.0f;
  auto px = render_material(*m, c);
  EXPECT_GT(colour_share(px, {0x1e, 0x1e, 0x24}, 3), 0.1);  // background shows around the panel
  expect_golden("clearcoat_materials", px);
}

TEST(Materials, TextureTransformGolden) {
  // KHR_texture_transform's test: every tile shows its check mark (or arrow) when offset,
  // rotation and scale are applied, a red cross when not.
  auto m = load(kAssimp + "textureTransform/TextureTransformTest.gltf");
  Camera c = camera_for(*m, 2.0f);
  c.yaw = 0.0f;
  c.pitch = 0.0f;
  auto px = render_material(*m, c);
  expect_golden("texture_transform", px);
}

// BoxTextured (external PNG) with its material edited: alphaMode MASK and BLEND, doubleSided.
std::string box_variant(const std::string& name, const std::string& material_extra, const std::string& pbr_extra) {
  const std::string src = kAssimp + "BoxTextured-glTF/";
  const std::string dir = tmp("box_" + name);
  std::filesystem::create_directories(dir);
  for (const char* f : {"BoxTextured0.bin", "CesiumLogoFlat.png"})
    std::filesystem::copy_file(src + f, dir + "/" + f, std::filesystem::copy_options::overwrite_existing);
  std::string text = slurp(src + "BoxTextured.gltf");
  auto replace = [&](const std::string& from, const std::string& to) {
    std::size_t at = text.find(from);
    if (at == std::string::npos) throw std::runtime_error("BoxTextured.gltf changed: no " + from);
    text.replace(at, from.size(), to);
  };
  replace("\"name\": \"Texture\"", "\"name\": \"Texture\"" + material_extra);
  replace("\"metallicFactor\": 0.0", "\"metallicFactor\": 0.0" + pbr_extra);
  std::ofstream(dir + "/box.gltf") << text;
  return dir + "/box.gltf";
}

TEST(Materials, AlphaModesAndDoubleSided) {
  const glm::ivec3 bg(0x1e, 0x1e, 0x24);
  auto frame = [&](const std::string& path, float radii) {
    auto m = load(path);
    Camera c = camera_for(*m, radii);
    return render_material(*m, c);
  };
  auto opaque = frame(box_variant("opaque", "", ""), 2.5f);
  const double box = 1.0 - colour_share(opaque, bg, 2);
  ASSERT_GT(box, 0.1);
  // MASK with alpha 0.4 under a cutoff of 0.5: every fragment is discarded.
  auto mask = frame(box_variant("mask", ", \"alphaMode\": \"MASK\"", ", \"baseColorFactor\": [1, 1, 1, 0.4]"), 2.5f);
  EXPECT_GT(colour_share(mask, bg, 2), 0.999);
  // The same alpha under a cutoff of 0.3 keeps them.
  auto kept = frame(box_variant("mask_kept", ", \"alphaMode\": \"MASK\", \"alphaCutoff\": 0.3", ", \"baseColorFactor\": [1, 1, 1, 0.4]"), 2.5f);
  EXPECT_LT(differing(kept, opaque), 0.01);
  // BLEND: the box covers as much, in colours between the background and the opaque box.
  auto blend = frame(box_variant("blend", ", \"alphaMode\": \"BLEND\"", ", \"baseColorFactor\": [1, 1, 1, 0.4]"), 2.5f);
  double sum_o = 0, sum_b = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < opaque.size(); i += 4) {
    bool on = std::abs(opaque[i] - bg.r) > 2 || std::abs(opaque[i + 1] - bg.g) > 2 || std::abs(opaque[i + 2] - bg.b) > 2;
    if (!on) continue;
    ++n;
    sum_o += opaque[i] + opaque[i + 1] + opaque[i + 2];
    sum_b += blend[i] + blend[i + 1] + blend[i + 2];
  }
  const double bg_sum = bg.r + bg.g + bg.b, mean_o = sum_o / double(n), mean_b = sum_b / double(n);
  EXPECT_GT(mean_b, bg_sum + 0.2 * (mean_o - bg_sum));
  EXPECT_LT(mean_b, bg_sum + 0.8 * (mean_o - bg_sum));
  // From inside the box only back faces face the camera: culled unless doubleSided.
  auto inside = frame(box_variant("single", "", ""), 0.05f);
  auto inside2 = frame(box_variant("double", ", \"doubleSided\": true", ""), 0.05f);
  EXPECT_GT(colour_share(inside, bg, 2), 0.999);
  EXPECT_LT(colour_share(inside2, bg, 2), 0.01);
}

// A gently bumpy height field (y = h(x, z), uv = ((x + 1) / 2, (z + 1) / 2)) with a constant
// normal map tilting the normal by kMapNormal in tangent space. kNone: no TANGENT (the derivative
// frame); kAligned: TANGENT along dP/du with w = 1, the frame glTF's convention gives such uvs (the
// derivative frame must agree); kRotated: the tangent turned in the tangent plane by an angle that
// varies over the surface, w = -1 (mirrored); kBaked: no normal map, NORMAL = the normal kRotated's
// frame and map give, which is what kRotated must show.
enum class Tangents { kNone, kAligned, kRotated, kBaked };

std::string normal_mapped_field(Tangents kind) {
  static const char* const names[] = {"none", "aligned", "rotated", "baked"};
  // A folder per process: parallel test processes rewriting one file would read each other's half.
  const std::string dir = tmp(std::string("field_") + names[int(kind)] + "." + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const glm::vec3 map_normal = glm::normalize(glm::vec3(0.55f, 0.35f, 0.75f));
  std::vector<uint8_t> texels;
  for (int k = 0; k < 16; ++k)
    for (int c = 0; c < 4; ++c) texels.push_back(c < 3 ? uint8_t(std::lround((0.5f * map_normal[c] + 0.5f) * 255.0f)) : 255);
  const glm::vec3 m = glm::vec3(texels[0], texels[1], texels[2]) / 255.0f * 2.0f - 1.0f;  // as the shader decodes it
  if (!write_png(dir + "/normal.png", 4, 4, texels)) throw std::runtime_error("cannot write " + dir);
  constexpr int N = 32;
  std::vector<float> pos, nrm, tan, uv;
  std::vector<uint32_t> idx;
  for (int j = 0; j <= N; ++j)
    for (int i = 0; i <= N; ++i) {
      const float x = -1.0f + 2.0f * float(i) / N, z = -1.0f + 2.0f * float(j) / N;
      const float hx = 0.24f * std::cos(3 * x) * std::cos(2 * z), hz = -0.16f * std::sin(3 * x) * std::sin(2 * z);
      glm::vec3 n = glm::normalize(glm::vec3(-hx, 1.0f, -hz));
      glm::vec3 t = glm::normalize(glm::vec3(1.0f, hx, 0.0f));
      t = glm::normalize(t - n * glm::dot(n, t));
      float w = 1.0f;
      if (kind == Tangents::kRotated || kind == Tangents::kBaked) {
        const float a = 1.2f + 0.8f * x;
        t = std::cos(a) * t + std::sin(a) * glm::cross(n, t);
        w = -1.0f;
      }
      const glm::vec3 b = glm::cross(n, t) * w;
      if (kind == Tangents::kBaked) n = glm::normalize(m.x * t + m.y * b + m.z * n);
      pos.insert(pos.end(), {x, 0.08f * std::sin(3 * x) * std::cos(2 * z), z});
      nrm.insert(nrm.end(), {n.x, n.y, n.z});
      tan.insert(tan.end(), {t.x, t.y, t.z, w});
      uv.insert(uv.end(), {0.5f * (x + 1.0f), 0.5f * (z + 1.0f)});
    }
  for (uint32_t j = 0; j < N; ++j)
    for (uint32_t i = 0; i < N; ++i) {
      const uint32_t a = j * (N + 1) + i, b = a + 1, c = a + N + 1, d = c + 1;
      idx.insert(idx.end(), {a, c, b, b, c, d});  // counter-clockwise seen from +y
    }
  pm::test::GltfText g;
  const int P = g.floats(pos, "VEC3"), Nn = g.floats(nrm, "VEC3"), T = g.floats(tan, "VEC4"), U = g.floats(uv, "VEC2");
  const int I = g.data(idx, pm::test::GltfText::kUInt, "SCALAR");
  std::string attributes = "\"POSITION\":" + std::to_string(P) + ",\"NORMAL\":" + std::to_string(Nn) + ",\"TEXCOORD_0\":" + std::to_string(U);
  if (kind == Tangents::kAligned || kind == Tangents::kRotated) attributes += ",\"TANGENT\":" + std::to_string(T);
  const std::string normal_texture = kind == Tangents::kBaked ? "" : ",\"normalTexture\":{\"index\":0}";
  const std::string body =
      "\"images\":[{\"uri\":\"normal.png\"}],\"textures\":[{\"source\":0}],"
      "\"materials\":[{\"pbrMetallicRoughness\":{\"baseColorFactor\":[0.8,0.8,0.8,1],\"metallicFactor\":0.0,\"roughnessFactor\":0.4},"
      "\"doubleSided\":true" + normal_texture + "}],"
      "\"meshes\":[{\"primitives\":[{\"attributes\":{" + attributes + "},\"indices\":" + std::to_string(I) + ",\"material\":0}]}],"
      "\"nodes\":[{\"mesh\":0}],\"scenes\":[{\"nodes\":[0]}],\"scene\":0";
  std::ofstream(dir + "/field.gltf") << g.json(body);
  return dir + "/field.gltf";
}

const std::string& field_container() {
  static const std::string path = built_container(normal_mapped_field(Tangents::kRotated), "field_rotated_pm.glb");
  return path;
}

Camera field_camera(const ViewModel& m) {
  Camera c = camera_for(m, 1.6f);
  c.pitch = 0.6f;
  return c;
}

TEST(Materials, NormalMapsUseTheFileTangents) {
  auto frame = [&](Tangents kind) {
    auto m = load(normal_mapped_field(kind));
    return render_material(*m, field_camera(*m));
  };
  auto none = frame(Tangents::kNone), aligned = frame(Tangents::kAligned), rotated = frame(Tangents::kRotated),
       baked = frame(Tangents::kBaked);
  const double field = 1.0 - colour_share(none, {0x1e, 0x1e, 0x24}, 2);
  ASSERT_GT(field, 0.3);
  const double d_aligned = differing(aligned, none), d_rotated = differing(rotated, baked), d_frames = differing(rotated, none);
  std::printf("file tangents along dP/du vs derivative frame %.3f%%, rotated file tangents vs their baked normals %.3f%%, "
              "rotated vs derivative frame %.3f%% (field covers %.1f%%)\n",
              100 * d_aligned, 100 * d_rotated, 100 * d_frames, 100 * field);
  EXPECT_LT(d_aligned, 0.01);            // glTF's convention (bitangent = cross(n, t) * w, towards -v) in both frames
  EXPECT_LT(d_rotated, 0.01);            // the rotated, mirrored file frame is the one drawn
  EXPECT_GT(d_frames, 0.2 * field);      // and it is not the derivative frame
  // Through a container (pmbuild carries TANGENT into the PM), at full detail: the same picture.
  auto pm_model = load(field_container());
  show_finest(*pm_model);
  EXPECT_LT(differing(render_material(*pm_model, field_camera(*pm_model)), rotated), 0.001);
}

// Geomorph blend 0 draws the coarse level in material mode too: the retired wedges' file
// tangents blend onto their parents' like the normals (else the normal map turns under them).
TEST(Materials, GeomorphBlendsFileTangents) {
  auto m = load(field_container(), 0.3f);
  DomainView& d = m->domains()[0];
  ASSERT_FALSE(d.morph->tangents().empty());
  const std::size_t n = d.pm->vsplit_count(), coarse = n / 40;
  LodSettings lod;
  lod.mode = LodMode::kLevel;
  lod.geomorph = false;
  lod.value = coarse;
  m->update_lod(lod, 1, 0);
  const Camera c = field_camera(*m);
  auto img_coarse = render_material(*m, c);
  lod.value = n;
  m->update_lod(lod, 1, 0);
  auto img_fine = render_material(*m, c);
  d.morph->set_blend(coarse, n, 0.0f);
  auto blend0 = render_material(*m, c);
  // Half way, every moving wedge's tangent is unit length with a handedness of +-1.
  d.morph->set_blend(coarse, n, 0.5f);
  for (const glm::vec4& t : d.morph->tangents()) {
    EXPECT_NEAR(glm::length(glm::vec3(t)), 1.0f, 1e-4f);
    EXPECT_EQ(std::abs(t.w), 1.0f);
  }
  d.morph->set_blend(coarse, n, 1.0f);
  auto blend1 = render_material(*m, c);
  double d0 = differing(blend0, img_coarse), d1 = differing(blend1, img_fine), dcf = differing(img_coarse, img_fine);
  std::printf("tangent geomorph: blend 0 vs coarse %.4f%%, blend 1 vs fine %.4f%% (coarse vs fine %.3f%%)\n", 100 * d0, 100 * d1,
              100 * dcf);
  EXPECT_LE(d0, 0.001);
  EXPECT_EQ(d1, 0.0);
  EXPECT_GT(dcf, 0.01);
}

TEST(Materials, DebugColouringsStay) {
  auto m = load(fox_container());
  LodSettings full;
  full.mode = LodMode::kFull;
  m->update_lod(full, 1.0f, 0.0f);
  Camera c = camera_for(*m, 2.0f);
  auto material = render_material(*m, c);
  for (Shading s : {Shading::kShaded, Shading::kFacets, Shading::kFaceLevel, Shading::kHeat}) {
    auto px = render(*m, c, s);
    EXPECT_LT(colour_share(px, {0, 0, 0}, 0), 0.975) << int(s);  // the model covers the frame's centre
    EXPECT_GT(differing(px, material), 0.02) << int(s);
  }
}

// ---------------------------------------------------------------------------------------------
// Crowds and overlays.

TEST(Crowd, InstancesShareVertexBuffersAndKeepTheirOwnLevels) {
  auto first = load(hand_container());
  Crowd crowd = make_crowd(std::move(first), 9);
  ASSERT_EQ(crowd.models.size(), 9u);
  const float r = crowd.models[0]->radius();
  // A 3 x 3 grid 2.5 radii apart, centred on the model.
  EXPECT_NEAR(glm::length(crowd.models[1]->offset() - crowd.models[0]->offset()), 2.5f * r, 1e-4f * r);
  EXPECT_NEAR(glm::length(crowd.models[4]->offset()), 0.0f, 1e-5f);
  for (auto& m : crowd.models) EXPECT_EQ(m->domains()[0].morph, nullptr);
  EXPECT_EQ(crowd.models[0]->shared_container(), crowd.models[8]->shared_container());
  Renderer& rr = gl().r;
  rr.upload(crowd.list());
  EXPECT_GT(rr.shared_bytes(), 0u);
  // Each instance holds its index buffer and face values only.
  const DomainView& d = crowd.models[0]->domains()[0];
  EXPECT_EQ(rr.instance_bytes(0), d.pm->face_count() * 3 * 4 + d.pm->face_count() * 4);
  // The camera close to one corner: near instances refine further than far ones.
  Camera cam;
  cam.target = crowd.models[0]->center() + crowd.models[0]->offset();
  cam.distance = 2.0f * r;
  LodSettings lod;
  lod.geomorph = false;
  lod.select.viewport_height = kH;
  crowd.set_pose(0, 0.3f);
  crowd.update_lod(lod, cam, 0.0f);
  EXPECT_GT(crowd.models[0]->triangles(), crowd.models[8]->triangles());
  rr.sync();
  EXPECT_EQ(rr.read_indices(0), crowd.models[0]->domains()[0].lod->indices());
  // Time offsets differ, so the instances are not posed alike.
  EXPECT_NE(crowd.models[1]->palette(0)[3], crowd.models[2]->palette(0)[3]);
}

TEST(Crowd, HeadlessCrowdCapture) {
  std::string csv = tmp("crowd.csv");
  std::string cmd = std::string(PMVIEW) + " --headless " + hand_container() + " --instances 16 --frames 3 --distance 1.5 --size 320x240 --capture " + csv +
                    " > " + tmp("crowd.txt");
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  int rows = 0;
  auto full = load(hand_container());
  while (std::getline(in, line)) {
    std::vector<double> v;
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, ',')) v.push_back(std::stod(f));
    ASSERT_EQ(v.size(), 12u);
    const pm::ProgressiveMesh& pm = *full->domains()[0].pm;
    EXPECT_GE(v[5], 16.0 * double(pm.base_face_count()));  // the total over the crowd
    EXPECT_LT(v[5], 16.0 * 0.5 * double(pm.face_count()));  // seen from 1.5 crowd radii, all are coarse
    EXPECT_GT(v[9], 0.0);
    ++rows;
  }
  EXPECT_EQ(rows, 3);
  std::ifstream txt(tmp("crowd.txt"));
  std::string all((std::istreambuf_iterator<char>(txt)), std::istreambuf_iterator<char>());
  EXPECT_NE(all.find("16 instances; per instance"), std::string::npos) << all;
}

TEST(Overlays, DifferenceAndSkeleton) {
  std::vector<uint8_t> a(4 * 4, 10), b = a;
  b[4] = 200;  // pixel 1 differs
  double f = difference_overlay(a, &b);
  EXPECT_DOUBLE_EQ(f, 0.25);
  EXPECT_EQ(b[4 + 3], 200);
  EXPECT_EQ(b[3], 0);
  auto m = load(std::string(PM_SOURCE_DIR) + "/assets/hand.glb");
  auto lines = skeleton_lines(*m);
  EXPECT_EQ(lines.size(), 2u * 16u);  // 17 joints, 16 bones
  // The heat map starts on a joint that moves some of the skin, by name in the panel.
  const int j = heaviest_joint(*m);
  double w = 0;
  for (std::size_t v = 0; v < m->scene().primitives[0].joints.size(); ++v)
    for (int k = 0; k < 4; ++k)
      if (m->scene().primitives[0].joints[v][std::size_t(k)] == j) w += m->scene().primitives[0].weights[v][std::size_t(k)];
  EXPECT_GT(w, 0.05 * double(m->scene().primitives[0].positions.size()));
  for (const glm::vec3& p : lines) EXPECT_LE(glm::length(p - m->center()), 1.5f * m->radius());
}

TEST(Viewer, FirstFrameStartsAtItsLevel) {
  // The first update jumps to the level asked for instead of geomorphing up from the base mesh.
  auto m = load(hand_container(), 0.3f);
  LodSettings lod;
  lod.mode = LodMode::kFull;
  m->update_lod(lod, 1.0f, 1.0f / 30);
  EXPECT_EQ(m->triangles(), m->full_triangles());
  EXPECT_FALSE(m->domains()[0].morph->blending());
}

TEST(Viewer, MsftLodChainMeshesAreNotDrawnOnTop) {
  std::string out = tmp("hand_lods.glb");
  ASSERT_EQ(std::system((std::string(PMBUILD) + " -i " + PM_SOURCE_DIR + "/assets/hand.glb --lods 0.5,0.25 -o " + out + " > /dev/null").c_str()), 0);
  auto m = load(out);
  ASSERT_EQ(m->domains().size(), 1u);
  EXPECT_TRUE(m->plain_primitives().empty());  // the chain's meshes hang from nodes outside the scene
  EXPECT_EQ(m->full_triangles(), m->domains()[0].pm->face_count());
}

TEST(Viewer, ChainModeRoundsUpToTheChainsLevels) {
  auto m = load(hand_container());
  const pm::SplitOrder& order = m->order();
  LodSettings lod;
  lod.geomorph = false;
  lod.select.viewport_height = kH;
  lod.chain = {0.5f, 0.25f, 0.1f};
  for (float radii : {2.0f, 6.0f, 20.0f, 80.0f}) {
    const std::size_t level = pm::select_level(order, radii * m->radius(), lod.select);
    lod.mode = LodMode::kLevel;
    lod.value = level;
    m->update_lod(lod, radii * m->radius(), 0);
    const std::size_t tris = m->triangles();
    lod.mode = LodMode::kChain;
    m->update_lod(lod, radii * m->radius(), 0);
    const std::size_t chain = m->level();
    EXPECT_GE(chain, level);
    EXPECT_GE(m->triangles(), tris);
    bool on_chain = chain == order.max_level();
    for (float f : lod.chain) on_chain |= chain == order.level_with_fraction(f);  // the writer's --lods levels
    EXPECT_TRUE(on_chain) << chain;
  }
}

// ---------------------------------------------------------------------------------------------
// The window, as a person uses it: pmview on an X server of the test's own (Xvfb picks a free
// display and reports it through -displayfd; killed after), driven by keys with xdotool. The
// window's own screenshot (P) of a fixed level must match the headless render of that level.


std::vector<uint8_t> read_png(const std::string& path, int* w, int* h) {
  int n = 0;
  stbi_uc* data = stbi_load(path.c_str(), w, h, &n, 4);
  if (!data) return {};
  std::vector<uint8_t> px(data, data + std::size_t(*w) * std::size_t(*h) * 4);
  stbi_image_free(data);
  return px;
}

// An X server of the test's own (Xvfb picks a free display) with one pmview window on it, run in
// `dir` (its working folder); both are killed when this goes, whatever happened.
class XWindow {
 public:
  XWindow(const std::string& dir, const std::string& args) : dir_(dir) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    if (std::system(("Xvfb -displayfd 3 -screen 0 800x600x24 -nolisten tcp 3>" + dir + "/display 2>" + dir + "/xvfb.log & echo $! > " +
                     dir + "/xvfb.pid").c_str()) != 0)
      return;
    std::string display;
    for (int i = 0; i < 100 && display.empty(); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      display = slurp(dir + "/display");
      while (!display.empty() && display.back() == '\n') display.pop_back();
    }
    if (display.empty()) {
      error_ = "Xvfb did not start (scripts/setup.sh installs it): " + slurp(dir + "/xvfb.log");
      return;
    }
    env_ = "DISPLAY=:" + display + " ";
    if (std::system(("cd " + dir + " && " + env_ + PMVIEW + " " + args + " > out.txt 2>&1 & echo $! > " + dir + "/pmview.pid").c_str()) != 0)
      return;
    // Polled while pmview runs (up to 60 s): a run that shoots and quits early leaves no window to
    // wait for (xdotool --sync would wait out its timeout).
    const std::string find = "cd " + dir + " && for i in $(seq 600); do env " + env_ +
                             "xdotool search --onlyvisible --name pmview > wid 2>/dev/null && break; "
                             "kill -0 $(cat pmview.pid) 2>/dev/null || break; sleep 0.1; done; test -s wid";
    if (std::system(find.c_str()) != 0) {
      error_ = "no pmview window: " + output();
      return;
    }
    window_ = slurp(dir + "/wid");
    window_ = window_.substr(0, window_.find('\n'));
  }
  // Waits for both to be gone: an X server still shutting down removes its socket after a new one
  // has taken the same display number (the next XWindow's pmview then found no display).
  ~XWindow() {
    for (const char* f : {"/pmview.pid", "/xvfb.pid"})
      std::system(("p=$(cat " + dir_ + f + " 2>/dev/null) && kill $p 2>/dev/null; for i in $(seq 50); do kill -0 $p 2>/dev/null || "
                   "break; sleep 0.1; done").c_str());
  }
  bool ok() const { return !window_.empty(); }
  const std::string& error() const { return error_; }
  const std::string& env() const { return env_; }
  const std::string& window() const { return window_; }
  std::string output() const { return slurp(dir_ + "/out.txt"); }
  // xdotool keys (names as xdotool spells them), then time for the frames they cause.
  bool keys(const std::string& k) const {
    bool sent = std::system(("env " + env_ + "xdotool key --window " + window_ + " --delay 150 " + k).c_str()) == 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    return sent;
  }
  // Esc closes the window (xdotool may then fail on the window gone: its status is not the test's);
  // waits for pmview to exit.
  void quit() const {
    std::system(("env " + env_ + "xdotool key --window " + window_ + " Escape 2>/dev/null").c_str());
    for (int i = 0; i < 100 && std::system(("kill -0 $(cat " + dir_ + "/pmview.pid) 2>/dev/null").c_str()) == 0; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }

 private:
  std::string dir_, env_, window_, error_;
};

TEST(Window, KeysDriveTheLevelAndTheWindowShotMatchesHeadless) {
  const std::string dir = tmp("window");
  XWindow x(dir, "--size 640x480 --clip none --geomorph 0 " + hand_container());
  ASSERT_TRUE(x.ok()) << x.error();
  ASSERT_TRUE(x.keys("Tab h p"));  // Tab moves no focus into a field: h hides the panel; a shot at the auto level
  ASSERT_TRUE(x.keys("l comma comma comma period n p"));  // fixed level, 3 collapses, 1 split, no highlight
  x.quit();
  const std::string out = x.output();
  std::printf("%s", out.c_str());
  std::size_t auto_level = 0, level = 0, levels = 0;
  int sw = 0, sh = 0;
  ASSERT_EQ(std::sscanf(out.c_str(), "pmview: wrote pmview-001.png (%dx%d, level %zu of %zu", &sw, &sh, &auto_level, &levels), 4) << out;
  std::size_t second = out.find("pmview: wrote pmview-002.png");
  ASSERT_NE(second, std::string::npos) << out;
  ASSERT_EQ(std::sscanf(out.c_str() + second, "pmview: wrote pmview-002.png (%dx%d, level %zu", &sw, &sh, &level), 3);
  EXPECT_EQ(sw, 640);  // the panel hidden: the 3D view is the whole window
  EXPECT_EQ(sh, 480);
  ASSERT_GE(auto_level, 3u);
  EXPECT_LT(auto_level, levels);
  EXPECT_EQ(level, auto_level - 2) << "L keeps the level; , , , . moves it by -2";
  EXPECT_FALSE(std::filesystem::exists(dir + "/imgui.ini")) << "nothing written to the working folder but the shots";
  // The same frame headless.
  const std::string ref = dir + "/headless.png";
  ASSERT_EQ(std::system((std::string(PMVIEW) + " --headless --size 640x480 --clip none --frames 1 --lod level:" + std::to_string(level) +
                         " --screenshot " + ref + " " + hand_container() + " > /dev/null").c_str()), 0);
  int aw = 0, ah = 0, bw = 0, bh = 0;
  auto a = read_png(dir + "/pmview-002.png", &aw, &ah), b = read_png(ref, &bw, &bh);
  ASSERT_EQ(aw, bw);
  ASSERT_EQ(ah, bh);
  ASSERT_FALSE(a.empty());
  EXPECT_LT(colour_share(a, {0x1e, 0x1e, 0x24}, 3), 0.97) << "the model is in view";
  double d = differing(a, b, 8);
  std::printf("window vs headless at level %zu: %.4f%% pixels differ\n", level, 100 * d);
  EXPECT_LE(d, 0.002);
  // The auto-level shot differs from the fixed one only by those few collapses: a small change.
  auto first = read_png(dir + "/pmview-001.png", &aw, &ah);
  EXPECT_LT(differing(first, a, 8), 0.05);
}

// Files dropped on the window as a file manager drops them (XDND, text/uri-list, through
// xdnd_drop): a container opens (its title, its levels), a damaged file leaves the model and
// says why, a plain glTF is built on a worker thread and its PM then shown.
TEST(Window, DroppedFilesOpen) {
  const std::string dir = tmp("window_drop");
  XWindow x(dir, "--size 640x480 --clip none --geomorph 0 " + hand_container());
  ASSERT_TRUE(x.ok()) << x.error();
  ASSERT_TRUE(x.keys("h"));
  // Presses P and waits for its "pmview: wrote" line (a loaded machine may take seconds per
  // frame): the shown model's level count and triangles.
  int shots = 0;
  auto shot = [&](std::size_t* levels, std::size_t* triangles) {
    if (!x.keys("p")) return false;
    ++shots;
    std::string out;
    auto written = [&] {
      int n = 0;
      for (std::size_t at = out.find("pmview: wrote "); at != std::string::npos; at = out.find("pmview: wrote ", at + 1)) ++n;
      return n;
    };
    for (int i = 0; i < 100 && (out = x.output(), written() < shots); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::size_t at = out.rfind("pmview: wrote ");
    if (at == std::string::npos || written() < shots) return false;
    std::size_t level = 0;
    return std::sscanf(out.c_str() + out.find('(', at), "(%*dx%*d, level %zu of %zu, %zu triangles", &level, levels, triangles) == 3;
  };
  auto drop = [&](const std::string& file) {
    const std::string log = dir + "/drop.txt";
    bool ok = std::system(("env " + x.env() + XDND_DROP + " " + x.window() + " '" + file + "' > " + log + " 2>&1").c_str()) == 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    if (!ok) ADD_FAILURE() << "xdnd_drop " << file << ": " << slurp(log);
    return ok;
  };
  std::size_t hand_levels = 0, fox_levels = 0, tris = 0;
  ASSERT_TRUE(shot(&hand_levels, &tris)) << x.output();
  // A container, from a folder whose name needs URI escapes.
  const std::string fox = dir + "/drop here/fox 100%.glb";
  std::filesystem::create_directories(dir + "/drop here");
  std::filesystem::copy_file(fox_container(), fox);
  ASSERT_TRUE(drop(fox));
  ASSERT_TRUE(shot(&fox_levels, &tris)) << x.output();
  EXPECT_EQ(fox_levels, load(fox_container())->max_level()) << "the Fox is shown";
  EXPECT_NE(fox_levels, hand_levels);
  ASSERT_EQ(std::system(("env " + x.env() + "xdotool getwindowname " + x.window() + " > " + dir + "/title").c_str()), 0);
  EXPECT_NE(slurp(dir + "/title").find("fox 100%.glb"), std::string::npos) << slurp(dir + "/title");
  // A damaged file: refused (the panel says why), the Fox stays.
  ASSERT_TRUE(drop(std::string(PM_SOURCE_DIR) + "/tests/data/bad/gltf_bin_chunk_past_end.glb"));
  std::size_t levels = 0;
  ASSERT_TRUE(shot(&levels, &tris)) << x.output();
  EXPECT_EQ(levels, fox_levels);
  // A plain glTF: shown as is (no levels), then its PM once the worker thread has built it.
  ASSERT_TRUE(drop(std::string(PM_SOURCE_DIR) + "/assets/hand.glb"));
  ASSERT_TRUE(shot(&levels, &tris)) << x.output();
  for (int i = 0; i < 40 && levels == 0; ++i) ASSERT_TRUE(shot(&levels, &tris)) << x.output();
  EXPECT_GT(levels, 0u) << "the built PM replaced the plain model";
  EXPECT_EQ(levels, hand_levels) << "the library's build of hand.glb is pmbuild's";
  x.quit();
}

// The screenshot pattern is never a printf format: only "%d" becomes the frame number, "%n" and
// "%x" stay in the file name as they are.
TEST(Viewer, ScreenshotPatternIsNotAFormat) {
  EXPECT_EQ(numbered_path("s%d%n%x.png", 12), "s12%n%x.png");
  EXPECT_EQ(numbered_path("plain.png", 3), "plain.png");
  const std::string dir = tmp("pattern");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::string cmd = std::string(PMVIEW) + " --headless " + hand_container() + " --frames 2 --every 1 --size 32x32 --screenshot '" +
                    dir + "/s%d%n%x%s.png' > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  EXPECT_TRUE(std::filesystem::exists(dir + "/s0%n%x%s.png"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/s1%n%x%s.png"));
}

// A plain glTF (no extension) is shown as it is, with a hint to run pmbuild.
TEST(Viewer, PlainGltfIsShownWithAHint) {
  const std::string out = tmp("plain_hint.txt");
  std::string cmd = std::string(PMVIEW) + " --headless --frames 1 --size 32x32 " + PM_SOURCE_DIR + "/assets/hand.glb 2> " + out + " > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(out);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("has no SKELPM_progressive_mesh extension: shown as it is, without continuous LOD (make a container with pmbuild -i"),
            std::string::npos) << text;
}

TEST(Viewer, BadOptionsFail) {
  std::string out = std::string(PMVIEW) + " --headless --bogus x.glb > /dev/null 2>&1";
  EXPECT_NE(std::system(out.c_str()), 0);
  out = std::string(PMVIEW) + " --headless --lod level:x " + hand_container() + " > /dev/null 2>&1";
  EXPECT_NE(std::system(out.c_str()), 0);
  for (const char* bad : {"--instances 0", "--lod chain:", "--lod chain:0.5,2", "--shading glossy"}) {
    out = std::string(PMVIEW) + " --headless " + bad + " " + hand_container() + " > /dev/null 2>&1";
    EXPECT_NE(std::system(out.c_str()), 0) << bad;
  }
}

// A model of many domains (assets/robot.glb): "level" is the model's level (one split order
// over every domain), the capture's level column is it, and auto LOD with tau 1 px keeps the
// robot whole at 1.5 radii and cuts it at 40.
TEST(Viewer, RobotLevelIsTheModelLevel) {
  const std::string container = tmp("robot_pm.glb");
  const std::string build = std::string(PMBUILD) + " -i " + PM_SOURCE_DIR + "/assets/robot.glb -o " + container + " -q";
  ASSERT_EQ(std::system(build.c_str()), 0) << build;
  auto m = load(container);
  ASSERT_EQ(m->domains().size(), 19u);
  ASSERT_EQ(m->max_level(), m->order().max_level());
  LodSettings lod;
  lod.mode = LodMode::kLevel;
  lod.geomorph = false;
  for (std::size_t k : {std::size_t(0), m->max_level() / 3, m->max_level()}) {
    lod.value = k;
    m->update_lod(lod, 1, 0);
    EXPECT_EQ(m->level(), k);
    EXPECT_EQ(m->triangles(), m->order().triangles(k));
    for (std::size_t d = 0; d < m->domains().size(); ++d) EXPECT_EQ(m->domains()[d].lod->level(), m->order().domain_level(d, k));
  }
  lod.value = m->max_level() + 5;  // past the end: the finest level, not beyond
  m->update_lod(lod, 1, 0);
  EXPECT_EQ(m->level(), m->max_level());

  for (const char* k : {"1.5", "40"}) {
    const std::string csv = tmp(std::string("robot_") + k + ".csv");
    const std::string run = std::string(PMVIEW) + " --headless " + container + " --frames 2 --geomorph 0 --distance " + k +
                            " --capture " + csv + " > /dev/null 2>&1";
    ASSERT_EQ(std::system(run.c_str()), 0) << run;
    std::ifstream f(csv);
    std::string line, last;
    while (std::getline(f, line)) last = line;
    // frame,time,distance_radii,distance_world,level,triangles,...
    std::stringstream row(last);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(row, cell, ',')) cells.push_back(cell);
    ASSERT_GE(cells.size(), 6u) << last;
    const std::size_t level = std::stoul(cells[4]), tris = std::stoul(cells[5]);
    const double kept = double(tris) / double(m->full_triangles());
    std::printf("robot at %s radii, tau 1 px, pmview's default size: level %zu of %zu, %zu triangles (%.1f%%)\n", k,
                level, m->max_level(), tris, 100 * kept);
    EXPECT_EQ(tris, m->order().triangles(level));
    if (std::string(k) == "1.5") {
      EXPECT_GE(kept, 0.8);
    } else {
      EXPECT_LT(kept, 0.3);
    }
  }
}


// ---------------------------------------------------------------------------------------------
// Issue 17: the capture's morphing column, framing over the clip, options, the environment and
// its golden images, the stats.

std::vector<std::vector<double>> read_capture(const std::string& csv) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string f;
    rows.emplace_back();
    while (std::getline(ss, f, ',')) rows.back().push_back(std::stod(f));
  }
  return rows;
}

// With geomorphs on, a frame whose triangles lag its level says so (morphing 1); a frame that
// says 0 draws its level's triangles; with --geomorph 0 no frame morphs.
TEST(Capture, MorphingSaysWhenTrianglesLagTheLevel) {
  auto m = load(hand_container());
  for (const char* g : {"0.3", "0"}) {
    const std::string csv = tmp(std::string("morphing_") + g + ".csv");
    const std::string cmd = std::string(PMVIEW) + " --headless " + hand_container() + " --frames 40 --distance 1.5:40 --size 320x240 --geomorph " +
                            g + " --capture " + csv + " > /dev/null";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
    int morphing = 0, lagging_unflagged = 0;
    for (const auto& v : read_capture(csv)) {
      ASSERT_EQ(v.size(), 12u);
      const bool lags = std::size_t(v[5]) != m->order().triangles(std::size_t(v[4]));
      morphing += v[10] > 0;
      lagging_unflagged += lags && v[10] == 0;
    }
    std::printf("--geomorph %s: %d of 40 frames morphing\n", g, morphing);
    EXPECT_EQ(lagging_unflagged, 0) << g;
    if (std::string(g) == "0") EXPECT_EQ(morphing, 0);
    else EXPECT_GT(morphing, 3);
  }
}

// The framing sphere holds every vertex of every sampled frame (the clip's, not the rest pose's);
// the headless camera frames it: distance_world = distance_radii x its radius.
TEST(Framing, SphereOverTheClipHoldsEveryFrame) {
  auto m = load(std::string(PM_SOURCE_DIR) + "/assets/hand.glb");
  for (int clip = 0; clip < int(m->scene().clips.size()); ++clip) {
    const Sphere s = m->clip_sphere(clip);
    const pm::Clip& c = m->scene().clips[std::size_t(clip)];
    float reach = 0;  // farthest vertex from the sphere's centre over 37 frames (not the sampled 24)
    for (int i = 0; i <= 36; ++i) {
      m->set_pose(clip, c.start + (c.end - c.start) * float(i) / 36.0f);
      const pm::Primitive& p = m->scene().primitives[0];
      for (std::size_t v = 0; v < p.positions.size(); ++v)
        reach = std::max(reach, glm::length(pm::skin_point(m->palette(p.skin), p.joints[v], p.weights[v], pm::kMaxInfluences, p.positions[v]) -
                                            s.center));
    }
    std::printf("clip %s: sphere radius %.4f (rest %.4f), farthest vertex %.4f\n", c.name.c_str(), s.radius, m->radius(), reach);
    EXPECT_LE(reach, 1.02f * s.radius) << c.name;
    EXPECT_GE(s.radius, 0.98f * m->radius() * 0.5f);
  }
  EXPECT_EQ(m->clip_sphere(-1).radius, m->radius());
  const std::string csv = tmp("framing.csv");
  ASSERT_EQ(std::system((std::string(PMVIEW) + " --headless " + hand_container() + " --clip clench --frames 1 --size 64x64 --capture " + csv +
                         " > /dev/null").c_str()), 0);
  auto rows = read_capture(csv);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_NEAR(rows[0][3], rows[0][2] * load(hand_container())->clip_sphere(find_clip(m->scene(), "clench")).radius, 1e-3 * rows[0][3]);
}

TEST(Framing, CrowdIsSeenFromAbove) {
  Crowd one = make_crowd(load(hand_container()), 1), nine = make_crowd(load(hand_container()), 9);
  EXPECT_NEAR(home_camera(one, 3).pitch, 0.15f, 1e-6f);
  EXPECT_GT(home_camera(nine, 3).pitch, 0.5f);  // 30 - 35 degrees down
  EXPECT_LT(home_camera(nine, 3).pitch, 0.62f);
  EXPECT_EQ(home_camera(nine, 3).target, nine.center);
  EXPECT_NEAR(home_camera(nine, 2).distance, 2 * nine.radius, 1e-5f);
  // The crowd's sphere holds every instance's.
  for (const auto& m : nine.models) EXPECT_LE(glm::length(m->center() + m->offset() - nine.center) + m->radius(), 1.0001f * nine.radius);
  const glm::vec4 grid = ground_grid(nine);
  EXPECT_GT(grid.w, 0.0f);
  EXPECT_NEAR(grid.y, nine.floor, 1e-6f);
}

TEST(Viewer, NewOptionsParseAndBadValuesFail) {
  std::string out;
  EXPECT_EQ(pmview_output("--headless --frames 1 --size 64x64 --exposure -1.5 --tonemap aces --grid " + hand_container(), &out), 0) << out;
  for (const char* bad : {"--exposure x", "--exposure 40", "--tonemap filmic", "--mouse maya"}) {
    EXPECT_EQ(pmview_output(std::string(bad) + " " + hand_container(), &out), 1) << bad;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  }
  EXPECT_EQ(pmview_output("--help", &out), 0);
  for (const char* word : {"--exposure", "--tonemap", "--grid", "--fullscreen", "--mouse", "morphing", "F11", "Home"})
    EXPECT_NE(out.find(word), std::string::npos) << word;
}

// The environment: the sky's irradiance from its 9 harmonics against a brute-force cosine
// integral; brighter from above than from below; level 0 is the sky itself, the last level blurred.
TEST(Environment, IrradianceMatchesTheSkyIntegral) {
  const EnvironmentMaps env = make_environment();
  ASSERT_EQ(env.levels.size(), 6u);
  for (glm::vec3 n : {glm::vec3(0, 1, 0), glm::vec3(0, -1, 0), glm::vec3(1, 0, 0), glm::normalize(glm::vec3(0.3f, 0.5f, -0.8f))}) {
    glm::vec3 e(0.0f);
    const int N = 200;
    for (int j = 0; j < N; ++j)
      for (int i = 0; i < 2 * N; ++i) {
        const glm::vec2 uv((float(i) + 0.5f) / float(2 * N), (float(j) + 0.5f) / float(N));
        const glm::vec3 d = equirect_direction(uv);
        const float dw = (3.14159265f / float(N)) * (3.14159265f / float(N)) * std::sin(uv.y * 3.14159265f);
        e += sky_radiance(d) * std::max(glm::dot(d, n), 0.0f) * dw;
      }
    const glm::vec3 sh = sh_irradiance(env.sh, n);
    std::printf("n (%.2f %.2f %.2f): irradiance %.3f %.3f %.3f, harmonics %.3f %.3f %.3f\n", n.x, n.y, n.z, e.r, e.g, e.b, sh.r, sh.g, sh.b);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(sh[k], e[k], 0.08f * e[k]);
  }
  EXPECT_GT(sh_irradiance(env.sh, glm::vec3(0, 1, 0)).b, 1.5f * sh_irradiance(env.sh, glm::vec3(0, -1, 0)).b);
  for (glm::vec3 d : {glm::vec3(0, 1, 0), glm::normalize(glm::vec3(1, 0.2f, 0.3f))}) {
    EXPECT_LT(glm::length(equirect_direction(equirect_uv(d)) - d), 1e-5f);
  }
  // Level 0 at the zenith row is the zenith's colour; the roughest level is near the mean.
  const glm::vec3 top = env.levels[0][std::size_t(env.width / 2)];
  EXPECT_LT(glm::length(top - sky_radiance(glm::vec3(0, 1, 0))), 0.05f);
  float spread0 = 0, spread5 = 0;
  for (const glm::vec3& c : env.levels[0]) spread0 = std::max(spread0, glm::length(c - env.levels[0][0]));
  for (const glm::vec3& c : env.levels[5]) spread5 = std::max(spread5, glm::length(c - env.levels[5][0]));
  EXPECT_LT(spread5, 0.8f * spread0);
}

// Spheres of roughness 0 to 1 (columns), dielectric above, metal below, under the built-in
// environment: a golden image of the lighting itself.
std::string material_spheres() {
  const std::string path = tmp("spheres." + std::to_string(getpid()) + ".gltf");
  constexpr int U = 32, V = 16;
  std::vector<float> pos, nrm;
  std::vector<uint32_t> idx;
  for (int j = 0; j <= V; ++j)
    for (int i = 0; i <= U; ++i) {
      const float th = 3.14159265f * float(j) / V, ph = 2 * 3.14159265f * float(i) / U;
      const glm::vec3 n(std::sin(th) * std::cos(ph), std::cos(th), std::sin(th) * std::sin(ph));
      pos.insert(pos.end(), {0.45f * n.x, 0.45f * n.y, 0.45f * n.z});
      nrm.insert(nrm.end(), {n.x, n.y, n.z});
    }
  for (uint32_t j = 0; j < V; ++j)
    for (uint32_t i = 0; i < U; ++i) {
      const uint32_t a = j * (U + 1) + i, b = a + 1, c = a + U + 1, d = c + 1;
      idx.insert(idx.end(), {a, b, c, b, d, c});
    }
  pm::test::GltfText g;
  const int P = g.floats(pos, "VEC3"), N = g.floats(nrm, "VEC3"), I = g.data(idx, pm::test::GltfText::kUInt, "SCALAR");
  std::string materials, meshes, nodes, roots;
  for (int row = 0; row < 2; ++row)
    for (int col = 0; col < 5; ++col) {
      const int k = row * 5 + col;
      const std::string base = row ? "[0.95,0.64,0.54,1]" : "[0.8,0.1,0.1,1]";
      materials += std::string(k ? "," : "") + "{\"pbrMetallicRoughness\":{\"baseColorFactor\":" + base + ",\"metallicFactor\":" +
                   (row ? "1" : "0") + ",\"roughnessFactor\":" + std::to_string(0.05 + 0.2375 * col) + "}}";
      meshes += std::string(k ? "," : "") + "{\"primitives\":[{\"attributes\":{\"POSITION\":" + std::to_string(P) + ",\"NORMAL\":" +
                std::to_string(N) + "},\"indices\":" + std::to_string(I) + ",\"material\":" + std::to_string(k) + "}]}";
      nodes += std::string(k ? "," : "") + "{\"mesh\":" + std::to_string(k) + ",\"translation\":[" + std::to_string(col - 2.0) + "," +
               std::to_string(0.5 - row) + ",0]}";
      roots += std::string(k ? "," : "") + std::to_string(k);
    }
  std::ofstream(path) << g.json("\"materials\":[" + materials + "],\"meshes\":[" + meshes + "],\"nodes\":[" + nodes +
                                "],\"scenes\":[{\"nodes\":[" + roots + "]}],\"scene\":0");
  return path;
}

Camera spheres_camera(const ViewModel& m) {
  Camera c;
  c.target = m.center();
  c.distance = 2.6f * m.radius();
  c.pitch = 0.1f;
  return c;
}

TEST(Materials, EnvironmentLightingGolden) {
  auto m = load(material_spheres());
  auto px = render_material(*m, spheres_camera(*m));
  expect_golden("environment_spheres", px);
  // The comparison can fail: one stop more, another tone map, the sun turned away, each differ
  // from the reference by more than its tolerance.
  DrawOptions brighter, aces, turned;
  brighter.exposure = 1.0f;
  aces.tone_map = ToneMap::kAces;
  turned.environment_yaw = 3.14159265f;
  for (const auto& [name, o] : {std::pair{"+1 EV", brighter}, std::pair{"ACES", aces}, std::pair{"sun behind", turned}}) {
    const double d = golden_difference("environment_spheres", render_material(*m, spheres_camera(*m), o));
    std::printf("environment_spheres, %s: %.2f%% pixels differ\n", name, 100 * d);
    EXPECT_GT(d, 0.01) << name;
  }
  // Rough spheres show no sharp sun: the sun's highlight on the smoothest metal is brighter than
  // on the roughest.
  auto peak = [&](int col) {
    int best = 0;
    const int cx = kW / 2 + int(float(col - 2) * float(kW) / 5.4f);
    for (int y = kH / 2; y < kH; ++y)
      for (int x = std::max(0, cx - 25); x < std::min(kW, cx + 25); ++x) {
        const uint8_t* p = &px[4 * (std::size_t(y) * kW + std::size_t(x))];
        best = std::max(best, p[0] + p[1] + p[2]);
      }
    return best;
  };
  EXPECT_GT(peak(0), peak(4) + 60);
}

TEST(Materials, ExposureScalesTheImage) {
  auto m = load(fox_container());
  show_finest(*m);
  Camera c = camera_for(*m, 2.8f);
  DrawOptions dark, bright;
  dark.exposure = -1.0f;
  bright.exposure = 1.0f;
  auto mean = [](const std::vector<uint8_t>& px) {
    double s = 0;
    for (std::size_t i = 0; i < px.size(); i += 4) s += px[i] + px[i + 1] + px[i + 2];
    return s / double(px.size());
  };
  const double a = mean(render_material(*m, c, dark)), b = mean(render_material(*m, c)), d = mean(render_material(*m, c, bright));
  EXPECT_LT(a, b);
  EXPECT_LT(b, d);
}

TEST(Viewer, StatsCountDrawCallsVerticesAndMemory) {
  auto m = load(hand_container());
  LodSettings lod;
  lod.mode = LodMode::kLevel;
  lod.geomorph = false;
  const pm::ProgressiveMesh& pm = *m->domains()[0].pm;
  std::size_t base = 0;
  for (const pm::PmPrimitive& p : pm.primitives) base += p.base_wedges;
  lod.value = 0;
  m->update_lod(lod, 1, 0);
  EXPECT_EQ(m->vertices(), base);
  std::size_t prev = base;
  for (std::size_t k : {m->max_level() / 4, m->max_level() / 2, m->max_level()}) {
    lod.value = k;
    m->update_lod(lod, 1, 0);
    EXPECT_GE(m->vertices(), prev);
    prev = m->vertices();
  }
  EXPECT_LE(prev, pm.wedge_count());
  EXPECT_GT(prev, pm.wedge_count() / 2);
  auto plain = load(std::string(PM_SOURCE_DIR) + "/assets/hand.glb");
  EXPECT_EQ(plain->vertices(), plain->scene().primitives[0].positions.size());
  Renderer& r = gl().r;
  render(*m, camera_for(*m), Shading::kShaded);
  EXPECT_EQ(r.last_draw().draw_calls, 1u);
  EXPECT_EQ(r.last_draw().triangles, m->triangles());
  EXPECT_GT(r.gpu_bytes(), r.instance_bytes(0));
  DrawOptions grid;
  grid.grid = glm::vec4(0, 0, 0, 0.1f);
  r.draw(camera_for(*m), grid, kW, kH);
  EXPECT_EQ(r.last_draw().draw_calls, 2u);  // the model and the grid
}

// The next collapse as the panel shows it: its split is the domain's last applied, its wedges
// those the split's corners change, and its sphere on the posed model.
TEST(Overlays, NextCollapseIsTheLastSplit) {
  auto m = load(hand_container());
  LodSettings lod;
  lod.mode = LodMode::kLevel;
  lod.geomorph = false;
  lod.value = m->max_level() / 2;
  m->update_lod(lod, 1, 0);
  pose_mid_clip(*m);
  const NextCollapse c = next_collapse(*m);
  ASSERT_TRUE(c.any);
  EXPECT_EQ(c.split, m->domains()[0].lod->level() - 1);
  EXPECT_EQ(c.error, m->domains()[0].pm->errors[c.split]);
  EXPECT_FALSE(c.fine.empty());
  EXPECT_FALSE(c.coarse.empty());
  EXPECT_LE(glm::length(c.where.center - m->center()), 1.5f * m->radius());
  EXPECT_LT(c.where.radius, 0.5f * m->radius());
  lod.value = 0;
  m->update_lod(lod, 1, 0);
  EXPECT_FALSE(next_collapse(*m).any);
}

// glTF cameras, read beside the materials: the assimp test scene's perspective and orthographic.
TEST(Cameras, SceneCamerasAreRead) {
  auto s = pm::load_scene(kAssimp + "cameras/Cameras.gltf");
  ASSERT_TRUE(s) << s.error().message;
  const std::vector<pm::SceneCamera> cams = pm::scene_cameras(*s);
  ASSERT_EQ(cams.size(), 2u);
  EXPECT_EQ(cams[0].node, 1);
  EXPECT_TRUE(cams[0].perspective);
  EXPECT_NEAR(cams[0].yfov, 0.7f, 1e-6f);
  EXPECT_FALSE(cams[1].perspective);
  EXPECT_NEAR(cams[1].ymag, 1.0f, 1e-6f);
  EXPECT_TRUE(pm::scene_cameras(pm::Scene{}).empty());
}


// The mouse and the home view as a person uses them: an orbit drag moves the view; Home, and F
// pressed twice, bring the home view back (the same picture); with --mouse three a right drag
// pans (the model moves sideways) where skelpm's right drag dollies.
class Shots {
 public:
  Shots(const XWindow& x, const std::string& dir) : x_(x), dir_(dir) {}
  // Presses P, waits for its line; the shot's pixels.
  std::vector<uint8_t> take() {
    if (!x_.keys("p")) return {};
    ++n_;
    char name[32];
    std::snprintf(name, sizeof name, "pmview-%03d.png", n_);
    for (int i = 0; i < 100 && x_.output().find(std::string("wrote ") + name) == std::string::npos; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    int w = 0, h = 0;
    return read_png(dir_ + "/" + name, &w, &h);
  }

 private:
  const XWindow& x_;
  std::string dir_;
  int n_ = 0;
};

bool drag(const XWindow& x, int button, int x0, int y0, int x1, int y1) {
  std::string cmd = "env " + x.env() + "xdotool mousemove --window " + x.window() + " " + std::to_string(x0) + " " + std::to_string(y0) +
                    " sleep 0.4 mousedown " + std::to_string(button) + " sleep 0.4";
  for (int k = 1; k <= 4; ++k)
    cmd += " mousemove --window " + x.window() + " " + std::to_string(x0 + (x1 - x0) * k / 4) + " " + std::to_string(y0 + (y1 - y0) * k / 4) +
           " sleep 0.3";
  cmd += " mouseup " + std::to_string(button);
  const bool ok = std::system(cmd.c_str()) == 0;
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  return ok;
}

// Mean x of the pixels that are not background.
double centroid_x(const std::vector<uint8_t>& px, int w) {
  double sx = 0, n = 0;
  for (std::size_t i = 0; i < px.size() / 4; ++i)
    if (std::abs(px[4 * i] - 0x1e) > 6 || std::abs(px[4 * i + 2] - 0x24) > 6) sx += double(i % std::size_t(w)), n += 1;
  return n ? sx / n : -1;
}

TEST(Window, HomeViewAndMouseSchemes) {
  const std::string dir = tmp("window_home");
  {
    XWindow x(dir, "--size 480x360 --clip none --geomorph 0 --lod full " + hand_container());
    ASSERT_TRUE(x.ok()) << x.error();
    ASSERT_TRUE(x.keys("h"));
    Shots shots(x, dir);
    const auto home = shots.take();
    ASSERT_FALSE(home.empty()) << x.output();
    ASSERT_TRUE(drag(x, 1, 200, 180, 300, 220));
    const auto orbited = shots.take();
    ASSERT_TRUE(x.keys("Home"));
    const auto back = shots.take();
    ASSERT_TRUE(drag(x, 1, 200, 180, 120, 150));
    ASSERT_TRUE(x.keys("f f"));
    const auto f_twice = shots.take();
    ASSERT_TRUE(drag(x, 1, 200, 180, 280, 180));
    ASSERT_TRUE(x.keys("f"));
    const auto f_once = shots.take();
    x.quit();
    ASSERT_FALSE(f_once.empty()) << x.output();
    const double d_orbit = differing(home, orbited), d_home = differing(home, back), d_f2 = differing(home, f_twice),
                 d_f1 = differing(home, f_once);
    std::printf("orbit drag %.2f%%, Home %.3f%%, F twice %.3f%%, F once (angles kept) %.2f%% of pixels differ from the home view\n",
                100 * d_orbit, 100 * d_home, 100 * d_f2, 100 * d_f1);
    EXPECT_GT(d_orbit, 0.01);
    EXPECT_LT(d_home, 0.002);
    EXPECT_LT(d_f2, 0.002);
    EXPECT_GT(d_f1, 0.01);
  }
  for (const char* scheme : {"three", "skelpm"}) {
    XWindow x(dir, std::string("--mouse ") + scheme + " --size 480x360 --clip none --geomorph 0 --lod full " + hand_container());
    ASSERT_TRUE(x.ok()) << x.error();
    ASSERT_TRUE(x.keys("h"));
    Shots shots(x, dir);
    const auto home = shots.take();
    ASSERT_TRUE(drag(x, 3, 200, 180, 320, 220));
    const auto dragged = shots.take();
    x.quit();
    ASSERT_FALSE(dragged.empty()) << x.output();
    const double shift = centroid_x(dragged, 480) - centroid_x(home, 480);
    std::printf("--mouse %s: a right drag of 120 px moves the model %.1f px\n", scheme, shift);
    if (std::string(scheme) == "three") EXPECT_GT(shift, 60.0);
    else EXPECT_LT(std::abs(shift), 10.0);  // a dolly: the model grows or shrinks in place
  }
}

// --window-shot writes the 3D view at --size (the panel hidden), as headless draws it.
TEST(Window, WindowShotIsTheRequestedSize) {
  const std::string dir = tmp("window_shot");
  XWindow x(dir, "--size 400x300 --clip none --geomorph 0 --lod full --frames 20 --window-shot " + dir + "/shot.png " + hand_container());
  // The window may be gone before it is found (20 frames, then the shot and quit): the shot is
  // what this test is about.
  for (int i = 0; i < 300 && !std::filesystem::exists(dir + "/shot.png"); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(std::filesystem::exists(dir + "/shot.png")) << x.error() << " " << x.output();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  int w = 0, h = 0, hw = 0, hh = 0;
  const auto shot = read_png(dir + "/shot.png", &w, &h);
  EXPECT_EQ(w, 400);
  EXPECT_EQ(h, 300);
  const std::string ref = dir + "/headless.png";
  ASSERT_EQ(std::system((std::string(PMVIEW) + " --headless --size 400x300 --clip none --lod full --frames 1 --screenshot " + ref + " " +
                         hand_container() + " > /dev/null").c_str()), 0);
  const auto headless = read_png(ref, &hw, &hh);
  ASSERT_EQ(shot.size(), headless.size());
  const double d = differing(shot, headless);
  std::printf("window shot vs headless, 400x300: %.4f%% pixels differ\n", 100 * d);
  EXPECT_LT(d, 0.002);
}

}  // namespace
}  // namespace pmview
