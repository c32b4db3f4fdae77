// Level selection from the camera: the coarsest level whose omitted error projects under a pixel
// budget, with hysteresis so a camera hovering at a threshold does not flicker between levels.
// Standard library + GLM only.
#pragma once
#include <cstddef>

#include "pm/progressive_mesh.h"

namespace pm {

struct SelectOptions {
  float tau_px = 1.0f;          // pixel budget for the omitted error (> 0)
  float viewport_height = 720;  // H, pixels (> 0)
  float fovy = 0.785398f;       // vertical field of view, radians, in (0, pi)
  // Hysteresis: refine as soon as the current level's omitted error projects above tau_px, but
  // coarsen only to a level whose omitted error projects under coarsen_ratio * tau_px. A level
  // is kept while its projected error lies in [coarsen_ratio * tau_px, tau_px]. In (0, 1].
  float coarsen_ratio = 0.7f;
};

// Pixels covered by an error of `err` model units seen at `distance` model units:
// err * H / (2 * d * tan(fovy / 2)). distance is clamped to at least 1e-6.
float projected_error(float err, float distance, const SelectOptions& options);

// The coarsest level (0 .. vsplit_count()) whose omitted error pm.errors[level] (0 at the finest
// level) projects at or under tau_px. O(log vsplit_count()); pm.errors must be non-increasing.
std::size_t select_level(const ProgressiveMesh& pm, float distance, const SelectOptions& options);

// select_level() with hysteresis around the level currently shown: the result is `current`
// clamped to [level for tau_px, level for coarsen_ratio * tau_px], so it only moves when the
// current level's projected error leaves [coarsen_ratio * tau_px, tau_px].
std::size_t select_level(const ProgressiveMesh& pm, float distance, const SelectOptions& options,
                         std::size_t current);

// The finest level with at most `triangles` live faces (0 if even the base mesh has more).
std::size_t level_for_triangles(const ProgressiveMesh& pm, std::size_t triangles);

}  // namespace pm
