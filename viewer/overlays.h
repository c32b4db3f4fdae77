// What the inspector draws over the model, computed without GL or ImGui (so tests can check it).
#pragma once
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "view_model.h"

namespace pmview {

// Face values marking the next collapse of a domain: the faces it removes (2) and the faces
// whose corners it moves (3), over the colour-by-level values (DomainView::face_level).
std::vector<float> collapse_highlight(const DomainView& d);

// The model's next collapse: it undoes the last split applied (model level - 1), in that split's
// domain. What the panel shows of it and where the camera goes to frame it (Z).
struct NextCollapse {
  bool any = false;  // false at level 0 (or with no progressive mesh)
  std::size_t domain = 0, split = 0;      // split: within the domain
  std::vector<uint32_t> coarse, fine;     // wedge ids (distinct): the fine ones merge into the coarse
  std::size_t faces_removed = 0, corners_moved = 0;
  float error = 0;   // the error omitted once collapsed (world units)
  float cost = -1;   // the builder's cost per triangle (ProgressiveMesh::costs), -1 when absent
  Sphere where;      // around its wedges as posed now, world units (the model's offset included)
};
NextCollapse next_collapse(const ViewModel& model);

// Line segments (pairs of world points) from each joint of every skin to its parent joint, as
// posed now (the model's offset included).
std::vector<glm::vec3> skeleton_lines(const ViewModel& model);

// The joint of skin 0 with the largest summed weight over the first domain's (or primitive's)
// wedges: where the heat map starts, so it shows something (joint 0 is often an unweighted root).
int heaviest_joint(const ViewModel& model);

// Compares two RGBA images of one size; turns `b` into an overlay (opaque red where a pixel
// differs by more than `tolerance` in any channel, transparent elsewhere) and returns the
// fraction of pixels that differ.
double difference_overlay(const std::vector<uint8_t>& a, std::vector<uint8_t>* b, int tolerance = 8);

}  // namespace pmview
