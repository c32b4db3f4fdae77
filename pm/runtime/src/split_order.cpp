// The merged order: a k-way merge of the domains' non-increasing cost (or error) lists (a heap
// keyed by (key, domain)), plus per domain the merged index of each of its splits for the way back.
#include "pm/split_order.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <queue>

namespace pm {

SplitOrder::SplitOrder(const std::vector<ProgressiveMesh>& domains) {
  std::vector<const ProgressiveMesh*> p;
  for (const ProgressiveMesh& d : domains) p.push_back(&d);
  build(p);
}

SplitOrder::SplitOrder(const std::vector<const ProgressiveMesh*>& domains) { build(domains); }

void SplitOrder::build(const std::vector<const ProgressiveMesh*>& domains) {
  std::size_t total = 0, base = 0;
  first_.clear();
  count_.clear();
  for (const ProgressiveMesh* d : domains) {
    first_.push_back(total);
    count_.push_back(d->vsplit_count());
    total += d->vsplit_count();
    base += d->base_face_count();
  }
  domain_.resize(total);
  errors_.resize(total);
  global_.resize(total);
  triangles_.assign(total + 1, base);

  // Merged by the splits' costs (squared error taken away per triangle) where every domain has
  // them, so that a prefix spends its triangles where they take away the most squared error; else
  // (containers before 2.3) by their errors.
  bool by_cost = true;
  for (const ProgressiveMesh* d : domains) by_cost = by_cost && d->costs.size() == d->vsplit_count();
  auto key = [&](const ProgressiveMesh& pm, std::size_t k) { return by_cost ? pm.costs[k] : pm.errors[k]; };
  // Heap entry: (key of the domain's next split, domain); largest first, then lowest domain.
  using Head = std::pair<float, uint32_t>;
  auto later = [](const Head& a, const Head& b) { return a.first != b.first ? a.first < b.first : a.second > b.second; };
  std::priority_queue<Head, std::vector<Head>, decltype(later)> heap(later);
  std::vector<std::size_t> next(domains.size(), 0);
  for (std::size_t d = 0; d < domains.size(); ++d)
    if (count_[d] > 0) heap.push({key(*domains[d], 0), uint32_t(d)});
  for (std::size_t i = 0; i < total; ++i) {
    const uint32_t d = heap.top().second;
    heap.pop();
    const ProgressiveMesh& pm = *domains[d];
    const std::size_t k = next[d]++;
    domain_[i] = d;
    errors_[i] = pm.errors[k];
    global_[first_[d] + k] = uint32_t(i);
    triangles_[i + 1] = triangles_[i] + (pm.face_offsets[k + 1] - pm.face_offsets[k]);
    if (next[d] < count_[d]) heap.push({key(pm, next[d]), d});
  }
  // The error omitted at a level is the largest of those still to come (in cost order they need
  // not fall off on their own).
  for (std::size_t i = total; i-- > 1;) errors_[i - 1] = std::max(errors_[i - 1], errors_[i]);
}

std::size_t SplitOrder::domain_level(std::size_t d, std::size_t level) const {
  auto begin = global_.begin() + std::ptrdiff_t(first_[d]);
  auto end = begin + std::ptrdiff_t(count_[d]);
  return std::size_t(std::lower_bound(begin, end, uint32_t(std::min(level, max_level()))) - begin);
}

std::vector<std::size_t> SplitOrder::domain_levels(std::size_t level) const {
  std::vector<std::size_t> out(domain_count());
  for (std::size_t d = 0; d < out.size(); ++d) out[d] = domain_level(d, level);
  return out;
}

std::size_t SplitOrder::model_level(const std::vector<std::size_t>& domain_levels) {
  return std::accumulate(domain_levels.begin(), domain_levels.end(), std::size_t(0));
}

std::size_t SplitOrder::level_for_triangles(std::size_t triangles) const {
  // triangles_ is non-decreasing: the last entry <= triangles.
  auto it = std::upper_bound(triangles_.begin(), triangles_.end(), triangles);
  return it == triangles_.begin() ? 0 : std::size_t(it - triangles_.begin()) - 1;
}

std::size_t SplitOrder::level_with_triangles(std::size_t triangles) const {
  auto it = std::lower_bound(triangles_.begin(), triangles_.end(), triangles);
  return std::min(std::size_t(it - triangles_.begin()), max_level());
}

std::size_t SplitOrder::level_with_fraction(double fraction) const {
  const double target = fraction * double(triangles(max_level()));
  return level_with_triangles(target <= 0.0 ? 0 : std::size_t(std::ceil(target - 1e-9)));
}

}  // namespace pm
