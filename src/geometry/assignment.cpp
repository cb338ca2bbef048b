#include "geometry/assignment.hpp"

#include <limits>

namespace lidvel {

std::vector<int> Hungarian(const Eigen::MatrixXd& cost_in, double forbidden) {
  const int rows = static_cast<int>(cost_in.rows()), cols = static_cast<int>(cost_in.cols());
  std::vector<int> result(rows, -1);
  if (rows == 0 || cols == 0) return result;
  const int n = std::max(rows, cols);
  // Square, padded with the forbidden cost; the potentials method of Jonker–Volgenant style.
  Eigen::MatrixXd c = Eigen::MatrixXd::Constant(n, n, forbidden);
  c.topLeftCorner(rows, cols) = cost_in.cwiseMin(forbidden);
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0), v(n + 1, 0), minv(n + 1);
  std::vector<int> p(n + 1, 0), way(n + 1, 0);
  std::vector<char> used(n + 1);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::fill(minv.begin(), minv.end(), inf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= n; ++j) {
        if (used[j]) continue;
        const double cur = c(i0 - 1, j - 1) - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= n; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0);
  }
  for (int j = 1; j <= n; ++j) {
    const int i = p[j] - 1, col = j - 1;
    if (i < rows && col < cols && cost_in(i, col) < forbidden) result[i] = col;
  }
  return result;
}

}  // namespace lidvel
