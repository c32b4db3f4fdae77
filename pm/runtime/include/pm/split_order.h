// One split order for a model of several domains: every domain's vertex splits merged by their
// cost (ProgressiveMesh::costs, the squared error a split takes away per triangle, largest first;
// by their world-space error where some domain has no costs), so a model level is a single number,
// a triangle budget over the model is one prefix that keeps about the least squared error, and one
// pixel budget selects every domain. Model level L applies the first L splits of the merged order;
// domain d then sits at the number of its own splits among them. Within a domain the order is its
// own; equal keys of different domains go in domain order.
// Standard library + GLM only.
#pragma once
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "pm/progressive_mesh.h"
#include "pm/select.h"

namespace pm {

class SplitOrder {
 public:
  SplitOrder() = default;
  // `domains` must have passed validate(); their errors must be in one unit (world units, as
  // the container stores them). Only their counts and errors are read; they need not outlive this.
  explicit SplitOrder(const std::vector<ProgressiveMesh>& domains);
  explicit SplitOrder(const std::vector<const ProgressiveMesh*>& domains);

  std::size_t domain_count() const { return first_.size(); }
  std::size_t max_level() const { return domain_.size(); }  // every split of every domain

  // Merged split i: its domain, and the error omitted at model level i: the largest error of
  // merged splits i and after (non-increasing in i).
  uint32_t domain_of(std::size_t split) const { return domain_[split]; }
  const std::vector<float>& errors() const { return errors_; }
  // The error omitted at model level `level` (0 at max_level()).
  float error_at(std::size_t level) const { return level < errors_.size() ? errors_[level] : 0.0f; }

  // The merged index of domain d's own split k (k < its split count).
  std::size_t model_split(std::size_t d, std::size_t k) const { return global_[first_[d] + k]; }
  // Domain d's level at model level `level`. O(log splits of d).
  std::size_t domain_level(std::size_t d, std::size_t level) const;
  // Every domain's level at model level `level`. O(domains log splits).
  std::vector<std::size_t> domain_levels(std::size_t level) const;
  // The model level of a set of domain levels that some model level gives (the sum of them).
  static std::size_t model_level(const std::vector<std::size_t>& domain_levels);

  // Live triangles of the whole model at `level`, and the finest level with at most `triangles`
  // (0 if even the base meshes have more). O(1) and O(log max_level()).
  std::size_t triangles(std::size_t level) const { return triangles_[std::min(level, max_level())]; }
  std::size_t level_for_triangles(std::size_t triangles) const;
  // The smallest level with at least `triangles` (max_level() when the finest has fewer).
  std::size_t level_with_triangles(std::size_t triangles) const;
  // The smallest level with at least `fraction` of the finest triangle count: one budget over
  // the whole model, spent where it takes away the most squared error.
  std::size_t level_with_fraction(double fraction) const;

 private:
  void build(const std::vector<const ProgressiveMesh*>& domains);
  std::vector<uint32_t> domain_;          // per merged split
  std::vector<float> errors_;             // per merged split
  std::vector<std::size_t> triangles_;    // per model level, max_level() + 1
  std::vector<std::size_t> first_;        // per domain: its first entry in global_
  std::vector<std::size_t> count_;        // per domain: its split count
  std::vector<uint32_t> global_;          // per domain, per own split: its merged index (CSR)
};

// The coarsest model level whose omitted error projects at or under options.tau_px, and the same
// with hysteresis around `current` (as select_level() on one domain, select.h).
std::size_t select_level(const SplitOrder& order, float distance, const SelectOptions& options);
std::size_t select_level(const SplitOrder& order, float distance, const SelectOptions& options,
                         std::size_t current);

}  // namespace pm
