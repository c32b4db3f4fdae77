// The builder's rigid vertices (PoseQuadrics): a vertex carried with its whole neighbourhood by
// one joint's rigid motion keeps one quadric in bind space instead of one per pose. Checked on a
// closed torus whose halves follow two joints: which vertices are rigid, and that every rigid
// vertex's quadric in each pose is the one its posed faces give.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "../pm/builder/src/collapse/simplifier.h"

namespace {

using namespace pm::detail;

constexpr int kU = 24, kV = 12;  // torus grid: kU around the ring, kV around the tube

uint32_t vertex_at(int u, int v) { return uint32_t(((u + kU) % kU) * kV + (v + kV) % kV); }
int joint_of(int u) { return u < kU / 2 ? 0 : 1; }

Domain torus() {
  Domain d;
  d.primitives = {0};
  d.influence_sets = 1;
  d.influence_limit = 4;
  for (int u = 0; u < kU; ++u)
    for (int v = 0; v < kV; ++v) {
      const double a = 2.0 * M_PI * u / kU, b = 2.0 * M_PI * v / kV;
      d.positions.push_back({(2.0 + std::cos(b)) * std::cos(a), (2.0 + std::cos(b)) * std::sin(a), std::sin(b)});
      pm::JointSet j{};
      pm::WeightSet w{};
      j[0] = uint16_t(joint_of(u));
      w[0] = 1.0f;
      d.joints.push_back(j);
      d.weights.push_back(w);
      DomainWedge wedge;
      wedge.vertex = vertex_at(u, v);
      d.wedges.push_back(wedge);
    }
  for (int u = 0; u < kU; ++u)
    for (int v = 0; v < kV; ++v) {
      d.face_wedges.push_back({vertex_at(u, v), vertex_at(u + 1, v), vertex_at(u + 1, v + 1)});
      d.face_wedges.push_back({vertex_at(u, v), vertex_at(u + 1, v + 1), vertex_at(u, v + 1)});
    }
  return d;
}

Affine affine(const glm::dmat4& m) {
  Affine a;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) a.m[4 * r + c] = m[c][r];
  return a;
}

enum class Joint0 { kStill, kGrows, kStretches };

// Bind, then two poses that turn and move joint 1; joint 0 stays, grows (a uniform scale: still
// a similarity) or stretches along x (not one).
PoseJoints poses(Joint0 joint0) {
  const glm::dmat4 id(1.0);
  const glm::dmat4 turn = glm::translate(id, glm::dvec3(0.3, -0.2, 0.5)) * glm::rotate(id, 0.7, glm::dvec3(0.2, 1.0, 0.4));
  const glm::dmat4 turn2 = glm::rotate(id, -1.1, glm::dvec3(1.0, 0.0, 0.3));
  const glm::dmat4 moved0 = joint0 == Joint0::kGrows       ? glm::scale(glm::rotate(id, 0.4, glm::dvec3(0, 0, 1)), glm::dvec3(1.1))
                            : joint0 == Joint0::kStretches ? glm::scale(id, glm::dvec3(1.1, 1.0, 1.0))
                                                           : id;
  return {{affine(id), affine(id)}, {affine(moved0), affine(turn)}, {affine(id), affine(turn2)}};
}

// Vertex w's quadric in pose p made from its faces' planes there, from the posed corners.
Quadric posed_faces_quadric(const CollapseMesh& m, const PoseJoints& joints, uint32_t w, int p) {
  Quadric q;
  for (uint32_t f : m.vf[w]) {
    glm::dvec3 y[3];
    for (int k = 0; k < 3; ++k) {
      const uint32_t c = m.fv[f][k];
      y[k] = apply(joints[p][m.joints[c][0]], m.x[c]);
    }
    glm::dvec3 n = glm::cross(y[1] - y[0], y[2] - y[0]);
    const double len = glm::length(n);
    n /= len;
    q.add_plane(n, -glm::dot(n, y[0]), 0.5 * len);
    q.area += 0.5 * len;
  }
  return q;
}

// The torus's mesh and quadrics under poses(joint0), as the simplifier makes them. Not moved
// once made: the mesh points at the domain and the quadrics at the mesh's positions.
struct Built {
  Domain d = torus();
  PoseJoints joints;
  CollapseMesh m;
  PoseQuadrics pq;
  Built(Joint0 joint0, int threads) : joints(poses(joint0)), m(make_mesh(d, joints)) {
    classify(m);
    pq = make_pose_quadrics(m, joints, {}, threads);
  }
  Built(const Built&) = delete;
};

TEST(RigidQuadrics, RigidVerticesAreThoseOneRigidJointCarriesWithTheirNeighbours) {
  for (Joint0 joint0 : {Joint0::kStill, Joint0::kGrows, Joint0::kStretches}) {
    const Built b(joint0, 2);
    const PoseQuadrics& pq = b.pq;
    std::size_t rigid = 0;
    for (int u = 0; u < kU; ++u)
      for (int v = 0; v < kV; ++v) {
        const uint32_t w = vertex_at(u, v);
        // The ring u-1..u+1 is on one joint away from the two seams between the halves; joint 0
        // is not rigid when it stretches.
        const bool one_joint = joint_of((u + kU - 1) % kU) == joint_of(u) && joint_of((u + 1) % kU) == joint_of(u);
        const bool expect = one_joint && !(joint0 == Joint0::kStretches && joint_of(u) == 0);
        EXPECT_EQ(!pq.stored(w), expect) << "u " << u << " v " << v << " joint 0 case " << int(joint0);
        if (expect) {
          EXPECT_EQ(pq.rigid_joint[w], joint_of(u));
        }
        rigid += !pq.stored(w);
      }
    EXPECT_EQ(rigid, std::size_t(joint0 == Joint0::kStretches ? 10 : 20) * kV);
  }
}

TEST(RigidQuadrics, EveryVertexsQuadricIsItsPosedFaces) {
  for (Joint0 joint0 : {Joint0::kStill, Joint0::kGrows}) {
    Built b(joint0, 1);
    const PoseJoints& joints = b.joints;
    const CollapseMesh& m = b.m;
    PoseQuadrics& pq = b.pq;
    std::size_t rigid = 0, stored = 0;
    for (uint32_t w = 0; w < m.x.size(); ++w) {
      (pq.stored(w) ? stored : rigid) += 1;
      for (int p = 0; p < pq.P; ++p) {
        const glm::dvec3 y = apply(joints[p][m.joints[w][0]], m.x[w]);
        EXPECT_NEAR(glm::length(posed(pq, w, p) - y), 0.0, 1e-6) << "vertex " << w << " pose " << p;
        const Quadric want = posed_faces_quadric(m, joints, w, p), got = world_quadric(pq, w, p);
        EXPECT_NEAR(got.area, want.area, 1e-6 * want.area) << "vertex " << w << " pose " << p;
        // Compared where it matters: away from the vertex by a tenth of an edge, in every direction,
        // and at the vertex itself (its error there is its own, own_error).
        for (const glm::dvec3& dir : {glm::dvec3(1, 0, 0), glm::dvec3(0, 1, 0), glm::dvec3(0, 0, 1), glm::dvec3(0.6, -0.8, 0)}) {
          const double e_want = want.eval(y + 0.05 * dir), e_got = got.eval(y + 0.05 * dir);
          EXPECT_NEAR(e_got, e_want, 1e-4 * e_want + 1e-12) << "vertex " << w << " pose " << p;
        }
        EXPECT_NEAR(own_error(pq, w, p), want.eval(posed(pq, w, p)), 1e-9) << "vertex " << w << " pose " << p;
      }
    }
    EXPECT_EQ(rigid, 20u * kV);
    EXPECT_EQ(stored, 4u * kV);
  }
}

// Two rigid vertices of one joint collapse into a rigid one whose bind quadric is their sum
// (collapse.cpp): about the kept vertex, where the other's planes do not pass, the sum has a
// gradient and a constant, and they must move with the joint as the posed faces do.
TEST(RigidQuadrics, SummedQuadricsMoveLikeTheirPosedFaces) {
  for (Joint0 joint0 : {Joint0::kStill, Joint0::kGrows}) {
    Built b(joint0, 1);
    std::size_t checked = 0;
    for (int u : {3, 17}) {  // one of each joint's rigid columns, and its neighbour along the ring
      const uint32_t w = vertex_at(u, 2), n = vertex_at(u + 1, 2);
      ASSERT_FALSE(b.pq.stored(w));
      ASSERT_FALSE(b.pq.stored(n));
      Quadric sum = uncentred(b.pq.rigid_q[w], b.m.x[w]);
      sum.add(uncentred(b.pq.rigid_q[n], b.m.x[n]));
      b.pq.rigid_q[w] = centred(sum, glm::vec3(b.m.x[w]));
      for (int p = 0; p < b.pq.P; ++p) {
        Quadric want = posed_faces_quadric(b.m, b.joints, w, p);
        want.add(posed_faces_quadric(b.m, b.joints, n, p));
        const Quadric got = world_quadric(b.pq, w, p);
        const glm::dvec3 y = apply(b.joints[p][b.m.joints[w][0]], b.m.x[w]);
        for (const glm::dvec3& at : {y, y + glm::dvec3(0.05, 0, 0), y + glm::dvec3(0, -0.05, 0.02)}) {
          EXPECT_NEAR(got.eval(at), want.eval(at), 1e-4 * want.eval(at)) << "vertex " << w << " pose " << p;
          EXPECT_GT(want.eval(at), 1e-6);  // the other vertex's planes miss this one
        }
        EXPECT_NEAR(own_error(b.pq, w, p), want.eval(y), 1e-4 * want.eval(y));
        ++checked;
      }
    }
    EXPECT_EQ(checked, 6u);
  }
}

}  // namespace
