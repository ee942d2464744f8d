#include "tracking/assignment.h"

#include <limits>

namespace yubi {

void Assignment::Solve(int n, int m, const std::vector<double>& cost, std::vector<int>* row_col) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  u_.assign(n + 1, 0);
  v_.assign(m + 1, 0);
  p_.assign(m + 1, 0);
  way_.assign(m + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p_[0] = i;
    int j0 = 0;
    minv_.assign(m + 1, kInf);
    used_.assign(m + 1, 0);
    do {
      used_[j0] = 1;
      const int i0 = p_[j0];
      double delta = kInf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used_[j]) continue;
        const double cur = cost[(i0 - 1) * m + (j - 1)] - u_[i0] - v_[j];
        if (cur < minv_[j]) {
          minv_[j] = cur;
          way_[j] = j0;
        }
        if (minv_[j] < delta) {
          delta = minv_[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used_[j]) {
          u_[p_[j]] += delta;
          v_[j] -= delta;
        } else {
          minv_[j] -= delta;
        }
      }
      j0 = j1;
    } while (p_[j0] != 0);
    do {
      const int j1 = way_[j0];
      p_[j0] = p_[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  row_col->assign(n, -1);
  for (int j = 1; j <= m; ++j)
    if (p_[j] != 0) (*row_col)[p_[j] - 1] = j - 1;
}

}  // namespace yubi
