// pmeval --compare: every method on each model at several triangle fractions, scored, written as
// a markdown table, JSON and an error-against-triangles chart (PNG).
#pragma once
#include <string>
#include <vector>

namespace pm::eval {

struct CompareOptions {
  std::vector<std::string> models;
  std::vector<double> fractions = {0.5, 0.25, 0.1, 0.05};
  int frames = 10;    // held-out frames per clip
  int random = 8;     // random poses
  int samples = 10000;
  int threads = 0;
  std::string out_dir = "docs";
  std::string gltfpack = "gltfpack";  // empty: leave gltfpack out
  std::vector<std::string> methods;   // by name (method_name, "gltfpack"); empty: all
  std::string command;                // the command line, quoted in the markdown
  bool quiet = false;
};

// Returns the process exit status; throws pm::Failure on unreadable input.
int run_compare(const CompareOptions& options);

}  // namespace pm::eval
