# The builder: training poses, welding into domains, the multi-pose quadric simplifier (src/collapse)
# and the vsplit stream it records. Standard library + GLM; no file formats.
skelpm_library(builder
  src/poses.cpp
  src/build.cpp
  src/world_scale.cpp
  src/domain.cpp
  src/wedge_attributes.cpp
  src/quadric.cpp
  src/collapse/collapse.cpp
  src/collapse/edge_cost.cpp
  src/collapse/pose_quadrics.cpp
  src/collapse/legality.cpp
  src/collapse/queue.cpp
  src/collapse/simplify.cpp
  src/collapse/topology.cpp
  src/edge_form.cpp
  src/stream.cpp
)
target_link_libraries(builder PUBLIC runtime glm::glm)
