// Evaluation: the surface metric (Eq. 3, RMS, Hausdorff), posing, and the baseline simplifiers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <tuple>

#include "eval/baselines.h"
#include "eval/metric.h"
#include "eval/posing.h"
#include "pm/gltf_import.h"
#include "pm/lod_state.h"
#include "pm/skeleton.h"
#include "test_data.h"

namespace pm::eval {
namespace {

// Rectangle [x0,x1] x [y0,y1] at height z, as an nx by ny grid of quads (two triangles each).
TriangleMesh grid(float x0, float x1, float y0, float y1, float z, int nx, int ny) {
  TriangleMesh m;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i)
      m.positions.emplace_back(x0 + (x1 - x0) * float(i) / float(nx), y0 + (y1 - y0) * float(j) / float(ny), z);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const uint32_t a = uint32_t(j * (nx + 1) + i), b = a + 1, c = a + uint32_t(nx + 1), d = c + 1;
      m.indices.insert(m.indices.end(), {a, b, d, a, d, c});
    }
  return m;
}

// UV sphere of radius 1 with a radial bump; nu % 4 == 0 and nv even put vertices on the six axis
// extremes, so without bump its bounding box is [-1, 1]^3. Pole rows give degenerate triangles.
TriangleMesh sphere(int nu, int nv, double bump = 0.0) {
  TriangleMesh m;
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) {
      const double th = M_PI * j / nv, ph = 2.0 * M_PI * i / nu;
      const double r = 1.0 + bump * std::sin(5.0 * ph) * std::sin(4.0 * th);
      m.positions.emplace_back(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph), r * std::cos(th));
    }
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const uint32_t a = uint32_t(j * (nu + 1) + i), b = a + 1, c = a + uint32_t(nu + 1), d = c + 1;
      m.indices.insert(m.indices.end(), {a, c, b, b, c, d});
    }
  return m;
}

TriangleMesh cube() {
  TriangleMesh m;
  for (int k = 0; k < 8; ++k) m.positions.emplace_back(k & 1 ? 1 : -1, k & 2 ? 1 : -1, k & 4 ? 1 : -1);
  m.indices = {0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4,
               2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6, 1, 3, 5, 3, 7, 5};
  return m;
}

// Every triangle split in four at its edge midpoints: the same surface, four times the triangles.
TriangleMesh subdivide(const TriangleMesh& in) {
  TriangleMesh m;
  m.positions = in.positions;
  for (std::size_t t = 0; t < in.indices.size(); t += 3) {
    const uint32_t a = in.indices[t], b = in.indices[t + 1], c = in.indices[t + 2];
    const uint32_t ab = uint32_t(m.positions.size()), bc = ab + 1, ca = ab + 2;
    m.positions.push_back(0.5f * (in.positions[a] + in.positions[b]));
    m.positions.push_back(0.5f * (in.positions[b] + in.positions[c]));
    m.positions.push_back(0.5f * (in.positions[c] + in.positions[a]));
    m.indices.insert(m.indices.end(), {a, ab, ca, ab, b, bc, ca, bc, c, ab, bc, ca});
  }
  return m;
}

double brute_force_distance2(const TriangleMesh& m, const glm::dvec3& p) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t t = 0; t < m.indices.size(); t += 3) {
    const glm::dvec3 a(m.positions[m.indices[t]]), b(m.positions[m.indices[t + 1]]), c(m.positions[m.indices[t + 2]]);
    if (!(glm::length(glm::cross(b - a, c - a)) > 0.0)) continue;  // the BVH skips degenerate ones too
    const glm::dvec3 q = closest_point_on_triangle(p, a, b, c);
    best = std::min(best, glm::dot(p - q, p - q));
  }
  return best;
}

// ---- metric ----

TEST(EvalMetric, ClosestPointKnownRegions) {
  const glm::dvec3 a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  auto near = [](glm::dvec3 x, glm::dvec3 y) { return glm::length(x - y) < 1e-12; };
  EXPECT_TRUE(near(closest_point_on_triangle({0.2, 0.3, 0.7}, a, b, c), {0.2, 0.3, 0}));  // face
  EXPECT_TRUE(near(closest_point_on_triangle({-1, -2, 0.5}, a, b, c), a));               // vertex A
  EXPECT_TRUE(near(closest_point_on_triangle({3, -1, 0}, a, b, c), b));                  // vertex B
  EXPECT_TRUE(near(closest_point_on_triangle({-0.1, 4, 1}, a, b, c), c));                // vertex C
  EXPECT_TRUE(near(closest_point_on_triangle({0.5, -1, 1}, a, b, c), {0.5, 0, 0}));      // edge AB
  EXPECT_TRUE(near(closest_point_on_triangle({-1, 0.5, -1}, a, b, c), {0, 0.5, 0}));     // edge AC
  EXPECT_TRUE(near(closest_point_on_triangle({1, 1, 2}, a, b, c), {0.5, 0.5, 0}));       // edge BC
  // Collinear corners: the nearest point of the segment.
  EXPECT_TRUE(near(closest_point_on_triangle({0.5, 1, 0}, a, b, {2, 0, 0}), {0.5, 0, 0}));
}

TEST(EvalMetric, ClosestPointMatchesDenseSearch) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> coord(-1000, 1000);  // only for test data, not the metric
  auto random_point = [&] { return glm::dvec3(coord(rng), coord(rng), coord(rng)) / 1000.0; };
  constexpr int kSteps = 300;
  for (int trial = 0; trial < 200; ++trial) {
    const glm::dvec3 a = random_point(), b = random_point(), c = random_point(), p = 2.0 * random_point();
    const glm::dvec3 q = closest_point_on_triangle(p, a, b, c);
    double grid_best = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= kSteps; ++i)
      for (int j = 0; i + j <= kSteps; ++j) {
        const glm::dvec3 x = a + (b - a) * (double(i) / kSteps) + (c - a) * (double(j) / kSteps);
        grid_best = std::min(grid_best, glm::length(p - x));
      }
    const double d = glm::length(p - q);
    const double spacing = std::max({glm::length(b - a), glm::length(c - a), glm::length(c - b)}) / kSteps;
    EXPECT_LE(d, grid_best + 1e-12) << "trial " << trial;
    EXPECT_GE(d, grid_best - spacing) << "trial " << trial;
  }
}

TEST(EvalMetric, BvhMatchesBruteForce) {
  const TriangleMesh m = sphere(64, 40, 0.15);  // ~5k triangles, some degenerate at the poles
  const TriangleBvh bvh(m);
  EXPECT_GT(bvh.triangle_count(), 4000u);
  EXPECT_LT(bvh.triangle_count(), m.indices.size() / 3);  // pole triangles left out
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.6, 1.6);  // test data only
  for (int k = 0; k < 1500; ++k) {
    glm::dvec3 p(u(rng), u(rng), u(rng));
    if (k % 3 == 0) p = glm::normalize(p) * (1.0 + 0.01 * u(rng));  // close to the surface
    ASSERT_DOUBLE_EQ(bvh.distance_squared(p), brute_force_distance2(m, p)) << "point " << k;
  }
  EXPECT_TRUE(std::isinf(TriangleBvh(TriangleMesh{}).distance_squared({0, 0, 0})));
}

TEST(EvalMetric, SamplingIsAreaUniformAndDeterministic) {
  // Two triangles, areas 1 : 3, plus a degenerate one that must never be sampled.
  TriangleMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {10, 0, 0}, {13, 0, 0}, {10, 2, 0}, {5, 5, 5}};
  m.indices = {0, 1, 2, 3, 4, 5, 6, 6, 0};
  const std::vector<glm::dvec3> s = sample_surface(m, 20000, 5);
  ASSERT_EQ(s.size(), 20000u);
  int first = 0;
  glm::dvec3 mean_first(0.0);
  for (const glm::dvec3& p : s) {
    EXPECT_EQ(p.z, 0.0);
    if (p.x < 5.0) {
      ++first;
      mean_first += p;
      EXPECT_LE(p.x / 1.0 + p.y / 2.0, 1.0 + 1e-12);  // inside triangle 0
    }
  }
  EXPECT_NEAR(first / 20000.0, 0.25, 0.015);
  mean_first /= double(first);
  EXPECT_NEAR(mean_first.x, 1.0 / 3.0, 0.01);  // centroid
  EXPECT_NEAR(mean_first.y, 2.0 / 3.0, 0.02);
  EXPECT_EQ(sample_surface(m, 20000, 5), s);
  EXPECT_NE(sample_surface(m, 20000, 6), s);
  // Pinned: std::mt19937 is fully specified and the uniform mapping is ours, so this point is the
  // same on every platform.
  TriangleMesh t;
  t.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  t.indices = {0, 1, 2};
  const glm::dvec3 p0 = sample_surface(t, 1, 1)[0];
  EXPECT_NEAR(p0.x, 0.84862225336154196, 1e-15);
  EXPECT_NEAR(p0.y, 9.7072117828778427e-05, 1e-17);
}

TEST(EvalMetric, IdenticalMeshesScoreZero) {
  const TriangleMesh m = sphere(96, 48, 0.1);
  const SurfaceError e = surface_error(m, m);
  EXPECT_LT(e.eq3, 1e-12);
  EXPECT_LT(e.rms, 1e-9);
  EXPECT_LT(e.hausdorff, 1e-9);
  EXPECT_GT(e.diagonal, 3.0);
}

TEST(EvalMetric, SubdividedCopyScoresZero) {
  const TriangleMesh m = sphere(96, 48, 0.1);
  const SurfaceError e = surface_error(m, subdivide(m));
  EXPECT_LT(e.rms, 1e-7);  // float midpoints: only rounding
  EXPECT_LT(e.hausdorff, 1e-6);
  const SurfaceError g = surface_error(grid(0, 1, 0, 1, 0, 1, 1), grid(0, 1, 0, 1, 0, 16, 16));
  EXPECT_LT(g.hausdorff, 1e-7);
}

// Unit square vs the same square lifted by h along its normal (differently triangulated): every
// sample is exactly h from the other surface, so Eq. 3 = h^2 / B, RMS = Hausdorff = h / B, B = sqrt 2.
TEST(EvalMetric, OffsetSquareMatchesAnalytic) {
  const double h = 0.0625;  // exact in float
  const double b = std::sqrt(2.0);
  const SurfaceError e = surface_error(grid(0, 1, 0, 1, 0, 1, 1), grid(0, 1, 0, 1, float(h), 5, 3), 5000);
  EXPECT_NEAR(e.diagonal, b, 1e-12);
  EXPECT_NEAR(e.eq3, h * h / b, 1e-12);
  EXPECT_NEAR(e.rms, h / b, 1e-12);
  EXPECT_NEAR(e.hausdorff, h / b, 1e-12);
}

// Original [0,2]x[0,1], simplified [0,1]x[0,1] in the same plane. Samples on the simplified square
// are at distance 0; on the original, half lie at x in (1,2] with d = x - 1, so
// sum d^2 = N * (1/2)(1/3) = N/6 and Eq. 3 = (N/6) / (2N B) = 1 / (12 B), B = sqrt 5,
// RMS = sqrt(1/12) / B, Hausdorff = 1 / B.
TEST(EvalMetric, HalfCoveredRectangleMatchesAnalytic) {
  const TriangleMesh original = grid(0, 2, 0, 1, 0, 2, 1), simplified = grid(0, 1, 0, 1, 0, 3, 3);
  const double b = std::sqrt(5.0);
  const SurfaceError e = surface_error(original, simplified);
  EXPECT_NEAR(e.diagonal, b, 1e-9);
  EXPECT_NEAR(e.eq3, 1.0 / (12.0 * b), 0.05 / (12.0 * b));  // sampling noise ~1.1%
  EXPECT_NEAR(e.rms, std::sqrt(1.0 / 12.0) / b, 0.03 * std::sqrt(1.0 / 12.0) / b);
  EXPECT_NEAR(e.hausdorff, 1.0 / b, 0.005 / b);
  // Swapping roles swaps B (to sqrt 2, the smaller square's), nothing else in expectation.
  const SurfaceError s = surface_error(simplified, original);
  EXPECT_NEAR(s.diagonal, std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(s.eq3 * s.diagonal, e.eq3 * e.diagonal, 0.05 * e.eq3 * e.diagonal);
}

TEST(EvalMetric, SymmetricOnSameBoundingBox) {
  const TriangleMesh a = sphere(128, 64), b = cube();
  const SurfaceError ab = surface_error(a, b), ba = surface_error(b, a);
  EXPECT_NEAR(ab.diagonal, ba.diagonal, 1e-6);
  EXPECT_NEAR(ab.diagonal, 2.0 * std::sqrt(3.0), 1e-5);
  EXPECT_GT(ab.rms, 0.02);
  EXPECT_NEAR(ab.eq3, ba.eq3, 0.03 * ab.eq3);
  EXPECT_NEAR(ab.rms, ba.rms, 0.02 * ab.rms);
  EXPECT_NEAR(ab.hausdorff, ba.hausdorff, 0.05 * ab.hausdorff);
  // The farthest points are the cube's corners, sqrt 3 - 1 from the unit sphere (a bit more from
  // the inscribed tessellation); samples only approach them.
  EXPECT_LT(ab.hausdorff * ab.diagonal, std::sqrt(3.0) - 1.0 + 0.01);
  EXPECT_GT(ab.hausdorff * ab.diagonal, 0.6);
}

TEST(EvalMetric, DegenerateTrianglesIgnoredEmptyIsInfinite) {
  const TriangleMesh a = sphere(48, 24, 0.1), b = sphere(40, 20, 0.1);
  TriangleMesh c = b;
  c.indices.insert(c.indices.end(), {0, 0, 1, 5, 6, 5});  // zero-area triangles
  const SurfaceError e = surface_error(a, b), f = surface_error(a, c);
  EXPECT_EQ(e.eq3, f.eq3);
  EXPECT_EQ(e.hausdorff, f.hausdorff);
  EXPECT_GT(e.rms, 0.0);

  TriangleMesh only_degenerate;
  only_degenerate.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  only_degenerate.indices = {0, 1, 2};
  EXPECT_TRUE(std::isinf(surface_error(a, only_degenerate).eq3));
  EXPECT_TRUE(std::isinf(surface_error(a, TriangleMesh{}).rms));
  EXPECT_TRUE(std::isinf(surface_error(TriangleMesh{}, a).hausdorff));
}

// ---- posing ----

Scene load_bcn() {
  Expected<Scene> scene = load_scene(test::test_model("BCN_Epileptic.glb"));
  if (!scene) throw std::runtime_error(scene.error().message);
  return std::move(*scene);
}

int first_skin_with_triangles(const Scene& scene) {
  for (const Primitive& p : scene.primitives)
    if (p.skin >= 0 && !p.indices.empty()) return p.skin;
  return -1;
}

TEST(EvalPosing, DomainMeshConcatenatesPrimitives) {
  const Scene scene = load_bcn();
  const int skin = first_skin_with_triangles(scene);
  ASSERT_GE(skin, 0);
  const SkinnedMesh m = domain_mesh(scene, skin);
  std::size_t vertices = 0, indices = 0;
  int sets = 0;
  for (const Primitive& p : scene.primitives)
    if (p.skin == skin) {
      vertices += p.positions.size();
      indices += p.indices.size();
      sets = std::max(sets, p.influence_sets);
    }
  EXPECT_EQ(m.positions.size(), vertices);
  EXPECT_EQ(m.joints.size(), vertices);
  EXPECT_EQ(m.weights.size(), vertices);
  EXPECT_EQ(m.indices.size(), indices);
  EXPECT_EQ(m.influences, std::max(4, 4 * sets));
  for (uint32_t i : m.indices) ASSERT_LT(i, vertices);
}

TEST(EvalPosing, BindPoseIsIdentity) {
  const Scene scene = load_bcn();
  const SkinnedMesh m = domain_mesh(scene, first_skin_with_triangles(scene));
  const TriangleMesh bind = pose(m, {});
  EXPECT_EQ(bind.positions, m.positions);
  EXPECT_EQ(bind.indices, m.indices);
  // Identity joint matrices with weights summing to one reproduce the bind positions too.
  const std::vector<glm::mat4> identity(scene.skins[std::size_t(first_skin_with_triangles(scene))].joints.size(),
                                        glm::mat4(1.0f));
  const TriangleMesh same = pose(m, identity);
  const double b = bbox_diagonal(bind);
  for (std::size_t v = 0; v < m.positions.size(); ++v) {
    float sum = 0.0f;
    for (int k = 0; k < m.influences; ++k) sum += m.weights[v][k];
    if (std::abs(sum - 1.0f) > 1e-3f) continue;
    ASSERT_LT(glm::length(same.positions[v] - m.positions[v]), 1e-3 * b) << "vertex " << v;
  }
}

TEST(EvalPosing, ScrambledWeightsOnlyShowWhenPosed) {
  const Scene scene = load_bcn();
  const int skin = first_skin_with_triangles(scene);
  ASSERT_FALSE(scene.clips.empty());
  const SkinnedMesh m = domain_mesh(scene, skin);
  SkinnedMesh scrambled = m;
  const std::size_t n = m.positions.size();
  for (std::size_t v = 0; v < n; ++v) {  // each vertex takes the skin data of a far-away one
    scrambled.joints[v] = m.joints[(v + n / 2) % n];
    scrambled.weights[v] = m.weights[(v + n / 2) % n];
  }
  const SurfaceError bind = surface_error(pose(m, {}), pose(scrambled, {}));
  EXPECT_LT(bind.rms, 1e-9);

  const Clip& clip = scene.clips[0];
  const float t = clip.start + 0.5f * (clip.end - clip.start);
  const std::vector<glm::mat4> joints = joint_matrices(scene, skin, global_transforms(scene, sample_clip(scene, 0, t)));
  const TriangleMesh posed = pose(m, joints);
  EXPECT_LT(surface_error(posed, pose(m, joints)).rms, 1e-9);  // posing is deterministic
  const SurfaceError wrong = surface_error(posed, pose(scrambled, joints));
  EXPECT_GT(wrong.rms, 1e-2);
  EXPECT_GT(wrong.hausdorff, 5e-2);
}

// A two-primitive progressive mesh with no splits: the level mesh is its base mesh, compacted.
TEST(EvalPosing, LevelMeshOfBaseMesh) {
  ProgressiveMesh pm;
  pm.skin = 0;
  pm.influence_sets = 1;
  pm.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {9, 9, 9}, {5, 0, 0}, {6, 0, 0}, {5, 1, 0}};
  for (std::size_t w = 0; w < pm.positions.size(); ++w) {
    JointSet j{};
    WeightSet wt{};
    j[0] = uint16_t(w);
    wt[0] = 1.0f;
    pm.joints.push_back(j);
    pm.weights.push_back(wt);
    pm.parent.push_back(kNoParent);
  }
  PmPrimitive p0;
  p0.wedge_begin = 0;
  p0.wedge_count = p0.base_wedges = 4;  // wedge 3 unused by any face
  p0.face_begin = 0;
  p0.face_count = p0.base_faces = 1;
  PmPrimitive p1;
  p1.primitive = 1;
  p1.wedge_begin = 4;
  p1.wedge_count = p1.base_wedges = 3;
  p1.face_begin = 1;
  p1.face_count = p1.base_faces = 1;
  pm.primitives = {p0, p1};
  pm.base_indices = {0, 1, 2, 4, 5, 6};
  pm.corner_offsets = {0};
  pm.face_offsets = {0};
  ASSERT_TRUE(validate(pm).ok());
  const LodState state(pm);
  const SkinnedMesh m = level_mesh(pm, state);
  ASSERT_EQ(m.indices.size(), 6u);
  EXPECT_EQ(m.positions.size(), 6u);
  EXPECT_EQ(m.influences, 4);
  for (std::size_t k = 0; k < 6; ++k) {
    const uint32_t w = pm.base_indices[k];
    EXPECT_EQ(m.positions[m.indices[k]], pm.positions[w]);
    EXPECT_EQ(m.joints[m.indices[k]][0], w);
  }
}

// ---- baselines ----

// Every output vertex is an input wedge with that wedge's skin data (meshopt keeps a subset; the
// OpenMesh path welds by position and keeps the first wedge at each position).
void expect_skin_carried(const SkinnedMesh& in, const SkinnedMesh& out) {
  std::map<std::tuple<float, float, float>, std::size_t> first;
  for (std::size_t v = 0; v < in.positions.size(); ++v)
    first.try_emplace(std::make_tuple(in.positions[v].x, in.positions[v].y, in.positions[v].z), v);
  ASSERT_EQ(out.joints.size(), out.positions.size());
  ASSERT_EQ(out.weights.size(), out.positions.size());
  for (std::size_t v = 0; v < out.positions.size(); ++v) {
    const glm::vec3& p = out.positions[v];
    auto it = first.find(std::make_tuple(p.x, p.y, p.z));
    ASSERT_NE(it, first.end()) << "vertex " << v << " is not an input vertex";
    bool found = false;  // some wedge at this position has exactly these weights
    for (std::size_t w = it->second; w < in.positions.size() && !found; ++w)
      found = in.positions[w] == p && in.joints[w] == out.joints[v] && in.weights[w] == out.weights[v];
    ASSERT_TRUE(found) << "vertex " << v << " lost its skin data";
  }
  for (uint32_t i : out.indices) ASSERT_LT(i, out.positions.size());
  EXPECT_EQ(out.indices.size() % 3, 0u);
  EXPECT_EQ(out.influences, in.influences);
}

SkinnedMesh skinned(const TriangleMesh& m) {
  SkinnedMesh s;
  s.positions = m.positions;
  s.indices = m.indices;
  for (std::size_t v = 0; v < m.positions.size(); ++v) {
    JointSet j{};
    WeightSet w{};
    j[0] = uint16_t(v % 7);
    w[0] = 1.0f;
    s.joints.push_back(j);
    s.weights.push_back(w);
  }
  return s;
}

TriangleMesh positions_only(const SkinnedMesh& m) { return TriangleMesh{m.positions, m.indices}; }

class EvalBaselines : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const Scene scene = load_bcn();
    mesh_ = new SkinnedMesh(domain_mesh(scene, first_skin_with_triangles(scene)));
  }
  static void TearDownTestSuite() {
    delete mesh_;
    mesh_ = nullptr;
  }
  void check(const SkinnedMesh& out, std::size_t target) {
    const std::size_t got = out.indices.size() / 3;
    EXPECT_GE(got, target * 8 / 10);
    EXPECT_LE(got, target * 12 / 10);
    expect_skin_carried(*mesh_, out);
    const SurfaceError e = surface_error(positions_only(*mesh_), positions_only(out));
    EXPECT_GT(e.rms, 1e-6);
    EXPECT_LT(e.rms, 5e-3);
    EXPECT_LT(e.hausdorff, 5e-2);
  }
  static SkinnedMesh* mesh_;
};
SkinnedMesh* EvalBaselines::mesh_ = nullptr;

TEST_F(EvalBaselines, MeshoptReachesQuarter) {
  const std::size_t target = mesh_->indices.size() / 3 / 4;
  check(simplify_meshopt(*mesh_, target), target);
}

TEST_F(EvalBaselines, OpenMeshReachesQuarter) {
  const std::size_t target = mesh_->indices.size() / 3 / 4;
  check(simplify_openmesh(*mesh_, target), target);
}

TEST(EvalBaselinesSynthetic, ReachTargetOnSphere) {
  const SkinnedMesh m = skinned(sphere(80, 40, 0.1));
  for (auto simplify : {&simplify_meshopt, &simplify_openmesh}) {
    const SkinnedMesh out = simplify(m, 1000);
    EXPECT_NEAR(double(out.indices.size() / 3), 1000.0, 100.0);
    expect_skin_carried(m, out);
    const SurfaceError e = surface_error(positions_only(m), positions_only(out));
    EXPECT_GT(e.rms, 0.0);
    EXPECT_LT(e.rms, 5e-3);
  }
}

TEST(EvalBaselinesSynthetic, NonManifoldInputDoesNotCrash) {
  // A fin of three triangles on one edge, a duplicated face, a flipped duplicate, a degenerate
  // face and an out-of-range index, next to a regular grid.
  SkinnedMesh m = skinned(grid(0, 1, 0, 1, 0, 8, 8));
  const uint32_t base = uint32_t(m.positions.size());
  const SkinnedMesh extra = skinned(TriangleMesh{{{0, 0, 0}, {1, 0, 0}, {0.5f, 1, 1}, {0.5f, -1, 1}, {0.5f, 0, -1}}, {}});
  m.positions.insert(m.positions.end(), extra.positions.begin(), extra.positions.end());
  m.joints.insert(m.joints.end(), extra.joints.begin(), extra.joints.end());
  m.weights.insert(m.weights.end(), extra.weights.begin(), extra.weights.end());
  m.indices.insert(m.indices.end(), {base, base + 1, base + 2, base, base + 1, base + 3, base, base + 1, base + 4,
                                     0, 1, 10, 0, 1, 10, 0, 10, 1, 2, 2, 3, 0, 1, base + 99});
  for (auto simplify : {&simplify_meshopt, &simplify_openmesh}) {
    const SkinnedMesh out = simplify(m, 20);
    EXPECT_GT(out.indices.size(), 0u);
    expect_skin_carried(m, out);
  }
  EXPECT_TRUE(simplify_meshopt(SkinnedMesh{}, 10).indices.empty());
  EXPECT_TRUE(simplify_openmesh(SkinnedMesh{}, 10).indices.empty());
}

}  // namespace
}  // namespace pm::eval
