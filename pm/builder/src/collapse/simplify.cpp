// The simplifier from top to bottom: the mesh and its kinds, the quadrics in every pose, then
// collapses cheapest first in passes until none is left (see simplifier.h).
#include <algorithm>
#include <utility>
#include <vector>

#include "../parallel.h"
#include "simplifier.h"

namespace pm::detail {

namespace {

// The candidate as the collapse of a into b, with its place: a kFixed collapse keeps its fixed end.
void orient(const CollapseMesh& m, const Candidate& e, uint32_t* a, uint32_t* b, Place* place) {
  *place = e.place;
  *a = e.a;
  *b = e.b;
  uint32_t fixed = *b;
  if (mode(m, *a, *b, &fixed, !place->breaks_seam) == Mode::kFixed && fixed == *a) std::swap(*a, *b);
  if (*a != e.a) {  // keep t relative to the (a, b) order used below
    place->t_attr = 1.0 - place->t_attr;
    place->t_weight = 1.0 - place->t_weight;
  }
}

}  // namespace

Simplified simplify(Domain& domain, const PoseJoints& poses, const BuildOptions& options,
                    const std::vector<glm::dvec3>& morph) {
  if (poses.empty()) throw Failure("no training poses");
  if (!morph.empty() && morph.size() != domain.positions.size() * poses.size())
    throw Failure("morph displacements: " + std::to_string(morph.size()) + " for " +
                  std::to_string(domain.positions.size()) + " vertices in " + std::to_string(poses.size()) + " poses");
  const int threads = thread_count(options.threads);
  CollapseMesh mesh = make_mesh(domain, poses);
  classify(mesh);
  PoseQuadrics pq = make_pose_quadrics(mesh, poses, morph, threads);

  EdgeScratch sc;  // for the costing done between collapses
  const Costing costing{options, mesh, pq, sc};
  CollapseQueue queue;
  CollapseScratch scratch;
  std::vector<uint32_t> rekinded;  // neighbours whose kind the last collapse changed
  std::vector<Ecol> ecols;
  const std::size_t V = mesh.x.size();
  ecols.reserve(V);  // at most one collapse per vertex
  std::size_t done = 0, limit = options.max_collapses;
  std::size_t possible = V;
  // Passes: an edge refused for legality may become legal once its neighbourhood changes, so
  // when the heap runs dry every edge is tried again until a pass collapses nothing.
  for (int pass = 0; pass < 16 && done < limit; ++pass) {
    clear(queue);
    push_all_edges(options, threads, mesh, pq, queue);
    std::size_t before = done;
    Candidate e;
    while (done < limit && pop(queue, mesh, &e)) {
      if (e.dirty) {
        evaluate_and_push(costing, queue, e.a, e.b);
        continue;
      }
      uint32_t a, b;
      Place place;
      orient(mesh, e, &a, &b, &place);
      JointSet j;
      WeightSet w;
      bool exact;
      blend_weights(mesh, a, b, place.t_weight, &j, &w, &exact);
      if (!legal(mesh, pq, scratch, a, b, place, j, w)) {
        Place alt;
        if (a == e.a && legal_alternative(costing, scratch, a, b, place, &alt)) push(queue, mesh, alt, a, b);
        continue;
      }
      ecols.push_back(collapse(mesh, pq, scratch, a, b, place, j, w));
      ++done;
      if (options.progress && done % 1024 == 0) options.progress(done, possible);
      neighbours(mesh, b, &scratch.ring);
      const bool b_rekinded = reclassify_around(mesh, b, scratch.ring, &rekinded);
      recost_after_collapse(costing, queue, b, a, scratch.ring, rekinded, b_rekinded, std::max(0.0, place.cost));
      for (uint32_t v : rekinded) push_edges(costing, queue, v);
    }
    if (done == before) break;
  }

  Simplified out;
  out.wedges = std::move(mesh.wedges);
  out.face_wedges = std::move(mesh.fw);
  out.face_alive = std::move(mesh.face_alive);
  out.ecols = std::move(ecols);
  for (uint32_t v = 0; v < V; ++v)
    out.locked_vertices += mesh.alive[v] && !mesh.vf[v].empty() && mesh.kind[v] == Kind::kLocked;
  out.non_manifold_faces = mesh.non_manifold_faces;
  return out;
}

}  // namespace pm::detail
