// What a user would pick instead of skelpm, run on the bind pose, the kept vertices' weights carried.
#pragma once
#include <cstddef>

#include "eval/posing.h"

namespace pm::eval {

// meshoptimizer's meshopt_simplify on the bind pose to about `target_triangles`.
// Vertices are a subset of the input's, so each keeps its own weights.
SkinnedMesh simplify_meshopt(const SkinnedMesh& mesh, std::size_t target_triangles);

// OpenMesh's Decimater with ModQuadric (halfedge collapses) on the bind pose, weights carried.
SkinnedMesh simplify_openmesh(const SkinnedMesh& mesh, std::size_t target_triangles);

}  // namespace pm::eval
