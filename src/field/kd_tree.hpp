// A static k-d tree over the field builder's kernel points, for the cut-off build's
// candidate queries: leaves of up to 8 points, a bounding box and the largest σ per node, and
// radius queries whose radius grows with each point's own σ, walked with an explicit fixed
// stack (no recursion, no allocation per query). Internal to src/field.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <vector>

#include "src/field/field.hpp"

namespace pcnl::field::detail {

/// A static k-d tree over the kernel points: leaves of up to 8 points, bounding boxes per
/// node, radius queries with an explicit fixed stack.
class KdTree {
 public:
  explicit KdTree(const std::vector<KernelPoint>& pts) : pts_(pts), index_(pts.size()) {
    std::iota(index_.begin(), index_.end(), 0u);
    if (!pts.empty()) build(0, static_cast<std::uint32_t>(pts.size()));
  }

  /// Visits every point p with |p − x| ≤ a + b·σ_p (a radius that grows with each point's
  /// own σ, so that a few wide kernels do not widen the search for all).
  template <class F>
  void within(const kin::Vec3& x, double a, double b, F&& visit) const {
    if (nodes_.empty()) return;
    std::uint32_t stack[96];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& n = nodes_[stack[--top]];
      const kin::Vec3 d = (n.lo - x).cwiseMax(x - n.hi).cwiseMax(0.0);
      const double rn = a + b * n.sigma_max;
      if (d.squaredNorm() > rn * rn) continue;
      if (n.leaf) {
        for (std::uint32_t i = n.begin; i < n.end; ++i) {
          const std::uint32_t k = index_[i];
          const double r = a + b * pts_[k].sigma;
          if ((pts_[k].p - x).squaredNorm() <= r * r) visit(k);
        }
      } else if (top + 2 <= 96) {
        stack[top++] = n.left;
        stack[top++] = n.right;
      }
    }
  }

 private:
  struct Node {
    kin::Vec3 lo = kin::Vec3::Zero(), hi = kin::Vec3::Zero();
    double sigma_max = 0.0;
    std::uint32_t begin, end, left = 0, right = 0;
    bool leaf = false;
  };

  std::uint32_t build(std::uint32_t begin, std::uint32_t end) {
    const auto id = static_cast<std::uint32_t>(nodes_.size());
    nodes_.push_back({});
    kin::Vec3 lo = kin::Vec3::Constant(INFINITY), hi = kin::Vec3::Constant(-INFINITY);
    double sigma_max = 0.0;
    for (std::uint32_t i = begin; i < end; ++i) {
      lo = lo.cwiseMin(pts_[index_[i]].p);
      hi = hi.cwiseMax(pts_[index_[i]].p);
      sigma_max = std::max(sigma_max, pts_[index_[i]].sigma);
    }
    Node n{lo, hi, sigma_max, begin, end};
    if (end - begin <= 8) {
      n.leaf = true;
      nodes_[id] = n;
      return id;
    }
    int axis;
    (hi - lo).maxCoeff(&axis);
    const std::uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(index_.begin() + begin, index_.begin() + mid, index_.begin() + end,
                     [&](std::uint32_t a, std::uint32_t b) { return pts_[a].p[axis] < pts_[b].p[axis]; });
    n.left = build(begin, mid);
    n.right = build(mid, end);
    nodes_[id] = n;
    return id;
  }

  const std::vector<KernelPoint>& pts_;
  std::vector<std::uint32_t> index_;
  std::vector<Node> nodes_;
};

}  // namespace pcnl::field::detail
