// A symmetric matrix of 6x6 blocks stored by block rows (both triangles), for the reduced
// camera systems of the multigrid levels. Host code (std::vector).
#pragma once

#include <algorithm>
#include <cstdint>
#include <utility>
#include <vector>

#include "estimator/geometry/types.hpp"

namespace swba::mg {

struct BlockCsr {
  std::uint32_t n = 0;                  // block rows (nodes)
  std::vector<std::uint32_t> row_begin;  // n + 1
  std::vector<std::uint32_t> col;        // block column of each stored block, sorted per row
  std::vector<Mat6> val;
  std::vector<std::uint32_t> diag;       // slot of block (i, i)

  // Pattern from (row, col) pairs (duplicates allowed; the diagonal is always added).
  void BuildPattern(std::uint32_t nodes, std::vector<std::pair<std::uint32_t, std::uint32_t>>* pairs) {
    n = nodes;
    for (std::uint32_t i = 0; i < n; ++i) pairs->emplace_back(i, i);
    std::sort(pairs->begin(), pairs->end());
    pairs->erase(std::unique(pairs->begin(), pairs->end()), pairs->end());
    row_begin.assign(n + 1, 0);
    col.resize(pairs->size());
    diag.assign(n, 0);
    for (std::size_t s = 0; s < pairs->size(); ++s) {
      ++row_begin[(*pairs)[s].first + 1];
      col[s] = (*pairs)[s].second;
      if ((*pairs)[s].first == (*pairs)[s].second) diag[(*pairs)[s].first] = static_cast<std::uint32_t>(s);
    }
    for (std::uint32_t i = 0; i < n; ++i) row_begin[i + 1] += row_begin[i];
    val.assign(pairs->size(), Mat6::Zero());
  }
  std::uint32_t Find(std::uint32_t i, std::uint32_t j) const {
    const auto b = col.begin() + row_begin[i], e = col.begin() + row_begin[i + 1];
    return static_cast<std::uint32_t>(std::lower_bound(b, e, j) - col.begin());
  }
  void SetZero() { std::fill(val.begin(), val.end(), Mat6::Zero()); }
  // y = A x (6n vectors).
  void Multiply(const std::vector<double>& x, std::vector<double>* y) const {
    y->assign(6 * static_cast<std::size_t>(n), 0.0);
    for (std::uint32_t i = 0; i < n; ++i) {
      Vec6 acc = Vec6::Zero();
      for (std::uint32_t s = row_begin[i]; s < row_begin[i + 1]; ++s) {
        acc.noalias() += val[s] * Eigen::Map<const Vec6>(x.data() + 6 * col[s]);
      }
      Eigen::Map<Vec6>(y->data() + 6 * i) = acc;
    }
  }
};

}  // namespace swba::mg
