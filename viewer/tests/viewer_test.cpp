// Rendering tests through OSMesa (headless, run by ctest): the same GL pipeline as pmview.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "app.h"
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

// The hand asset's container, built once per run with pmbuild.
const std::string& hand_container() {
  static std::string path = [] {
    std::string out = tmp("hand_pm.glb");
    std::string cmd = std::string(PMBUILD) + " -i " + PM_SOURCE_DIR + "/assets/hand.glb -o " + out + " > /dev/null";
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("pmbuild failed: " + cmd);
    return out;
  }();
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
  r.draw(m, c, o, kW, kH);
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

void pose_mid_clip(ViewModel& m) {
  const pm::Clip& c = m.scene().clips.at(0);
  m.set_pose(0, 0.5f * (c.start + c.end));
}

TEST(Viewer, OsMesaGivesACoreContextAndTheShadersCompile) {
  EXPECT_NO_THROW(gl());
}

TEST(Viewer, FinestLevelRendersLikeTheInputModel) {
  auto pmm = load(hand_container());
  auto input = load(std::string(PM_SOURCE_DIR) + "/assets/hand.glb");
  ASSERT_FALSE(pmm->domains().empty());
  ASSERT_TRUE(input->domains().empty());
  LodSettings full;
  full.mode = LodMode::kFull;
  full.geomorph = false;
  pmm->update_lod(full, 1.0f, 0.0f);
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
  pm::Scene cpu = s;
  cpu.primitives.resize(1);
  pm::Primitive& p = cpu.primitives[0];
  p.positions = posed.positions;
  p.indices = posed.indices;
  p.normals.clear();
  p.joints.clear();
  p.weights.clear();
  p.influence_sets = 0;
  p.skin = -1;
  p.node = -1;
  ViewModel cm(std::move(cpu));
  auto ref = render(cm, c, Shading::kFacets);
  double d = differing(gpu, ref, 12);
  std::printf("GPU vs CPU skinning: %.4f%% pixels differ\n", 100 * d);
  EXPECT_LE(d, 0.002);
  EXPECT_GT(covered(gpu), std::size_t(kW * kH / 20));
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
    r.sync(*m);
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

TEST(Viewer, GeomorphEndsRenderAsCoarseAndFine) {
  auto m = load(hand_container(), 0.3f);
  pose_mid_clip(*m);
  Camera c = camera_for(*m);
  DomainView& d = m->domains()[0];
  const std::size_t n = d.pm->vsplit_count(), coarse = n / 10;
  LodSettings lod;
  lod.mode = LodMode::kLevel;
  lod.geomorph = false;
  lod.value = coarse;
  m->update_lod(lod, 1, 0);
  auto img_coarse = render(*m, c, Shading::kFacets);
  lod.value = n;
  m->update_lod(lod, 1, 0);
  auto img_fine = render(*m, c, Shading::kFacets);
  d.morph->set_blend(coarse, n, 0.0f);
  auto blend0 = render(*m, c, Shading::kFacets);
  d.morph->set_blend(coarse, n, 1.0f);
  auto blend1 = render(*m, c, Shading::kFacets);
  double d0 = differing(blend0, img_coarse), d1 = differing(blend1, img_fine), dcf = differing(img_coarse, img_fine);
  std::printf("geomorph blend 0 vs coarse %.4f%%, blend 1 vs fine %.4f%% (coarse vs fine %.3f%%)\n", 100 * d0, 100 * d1, 100 * dcf);
  EXPECT_LE(d0, 0.001);
  EXPECT_EQ(d1, 0.0);
  EXPECT_GT(dcf, 0.01);  // the two levels do look different
}

TEST(Viewer, DistanceSweepCaptureTrianglesFall) {
  std::string csv = tmp("sweep.csv"), png = tmp("sweep.png");
  std::string cmd = std::string(PMVIEW) + " --headless " + hand_container() + " --frames 40 --distance 1.5:60 --size 320x240 --capture " +
                    csv + " --screenshot " + png;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "frame,time,distance,level,triangles,vsplits,lod_ms,draw_ms,draw_wall_ms");
  std::vector<double> tris, dist;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string f;
    std::vector<double> v;
    while (std::getline(ss, f, ',')) v.push_back(std::stod(f));
    ASSERT_EQ(v.size(), 9u);
    dist.push_back(v[2]);
    tris.push_back(v[4]);
    EXPECT_GE(v[7], 0.0);
    EXPECT_GT(v[8], 0.0);
  }
  ASSERT_EQ(tris.size(), 40u);
  for (std::size_t i = 1; i < tris.size(); ++i) {
    EXPECT_GT(dist[i], dist[i - 1]);
    EXPECT_LE(tris[i], tris[i - 1]) << "frame " << i;
  }
  EXPECT_LT(tris.back(), 0.2 * tris.front());
  EXPECT_TRUE(std::filesystem::file_size(png) > 1000);
}

TEST(Viewer, BadOptionsFail) {
  std::string out = std::string(PMVIEW) + " --headless --bogus x.glb > /dev/null 2>&1";
  EXPECT_NE(std::system(out.c_str()), 0);
  out = std::string(PMVIEW) + " --headless --lod level:x " + hand_container() + " > /dev/null 2>&1";
  EXPECT_NE(std::system(out.c_str()), 0);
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
    // frame,time,distance,level,triangles,...
    std::stringstream row(last);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(row, cell, ',')) cells.push_back(cell);
    ASSERT_GE(cells.size(), 5u) << last;
    const std::size_t level = std::stoul(cells[3]), tris = std::stoul(cells[4]);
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

}  // namespace
}  // namespace pmview
