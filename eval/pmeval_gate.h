// pmeval --gate REFERENCE NEW: whether a builder change keeps skelpm's quality over a corpus.
// Both files are pmeval --compare JSON (compare.json). Cells: every model x fraction x {held-out
// animated, random-pose} mean RMS/B of skelpm; the greedy collapse order is chaotic on small models
// (a cell moves by up to ~10% when only the search's t grid changes), so a change is judged over
// the corpus: it passes when the geometric mean of new / reference over all cells is <= 1.00, each
// model's geometric mean <= 1.03, no cell > 1.15, and skelpm stays first among the methods in
// every cell it leads in the reference (NEW's own rows of the other methods, else REFERENCE's).
#pragma once
#include <string>

namespace pm::eval {

struct GateLimits {
  double overall = 1.00, per_model = 1.03, per_cell = 1.15;
};

// Prints the figures, the worst model and cell and every failure; returns 0 on a pass, 1 on a
// fail. Throws pm::Failure when a file cannot be read or lacks a cell of REFERENCE.
int run_gate(const std::string& reference_path, const std::string& new_path, const GateLimits& limits = {});

}  // namespace pm::eval
