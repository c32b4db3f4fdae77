// pmeval's comparison of one simplified model against its original, as data: what `pmeval
// ORIGINAL RESULT --json` writes. Shared by pmeval and the Python module (skelpm.evaluate).
#pragma once
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace pm::eval {

struct EvaluateOptions {
  std::string original, result;  // ORIGINAL (skeleton and clips) and RESULT (a container or any skinned glTF)
  // Container levels to score, at most one of the three (none: ratios 1, 0.5, 0.25, 0.1, 0.05).
  std::vector<long> levels;      // model levels (0 = coarsest)
  std::vector<double> tris;      // the model levels with at least N triangles
  std::vector<double> ratios;    // the model levels with at least this fraction of the triangles
  int frames = 10;               // held-out frames per clip
  int random = 0;                // random poses
  int samples = 20000;           // surface samples per mesh and pose
  bool bind_only = false;
  int threads = 0;               // 0 = every core
};

struct Evaluation {
  nlohmann::json figures;        // pmeval's --json document
  std::size_t original_joints = 0, frame_count = 0, random_count = 0, clips = 0;
};

// Thrown with pmeval's message (without the "pmeval: " prefix).
struct EvaluateError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

Evaluation evaluate(const EvaluateOptions& options);

}  // namespace pm::eval
