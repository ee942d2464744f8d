#pragma once

#include <vector>

namespace yubi {

// Min-cost assignment of n rows to m >= n columns (the Hungarian method with potentials,
// O(n² m)): every row gets a column of its own, at the least total cost. The labeller matches its
// labels (rows) to the frame's points (columns) with it. Buffers are kept between calls, so one
// object per caller allocates little once warmed up.
class Assignment {
 public:
  // Entries no row may take: finite, so that the potentials stay finite. A row whose best column
  // costs this much has no feasible column; the caller checks the cost of what it got.
  static constexpr double kForbidden = 1e9;

  // cost is row-major n × m with n <= m; row_col[r] receives the column of row r.
  void Solve(int n, int m, const std::vector<double>& cost, std::vector<int>* row_col);

 private:
  std::vector<double> u_, v_, minv_;
  std::vector<int> p_, way_;
  std::vector<char> used_;
};

}  // namespace yubi
