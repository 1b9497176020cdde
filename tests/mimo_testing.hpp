// Test helpers for groups of coupled axes (mimo_system.hpp): seeded random coupled transfer
// matrices and the lifted block matrix built by loops, sharing no code with the library's
// lifting.
#pragma once

#include <random>
#include <vector>

#include "testing.hpp"

namespace ilc::testing {

/// An m x m transfer matrix: every entry stable, strictly proper, orders 1 .. max_order, lightly
/// damped (pole radius up to 0.97), delays 0-2.
inline TransferMatrix random_coupled(std::mt19937_64& rng, int m, int max_order) {
  std::uniform_int_distribution<int> order(1, max_order), delay(0, 2);
  std::vector<std::vector<TransferFunction>> rows;
  for (int i = 0; i < m; ++i) {
    std::vector<TransferFunction> row;
    for (int j = 0; j < m; ++j) {
      const TransferFunction g = random_stable(rng, order(rng), true, 0.97);
      std::vector<double> num(static_cast<std::size_t>(delay(rng)), 0.0);
      num.insert(num.end(), g.num().begin(), g.num().end());
      row.emplace_back(num, g.den());
    }
    rows.push_back(std::move(row));
  }
  return TransferMatrix(std::move(rows));
}

/// The lifted block matrix by loops: block (i, j) is the Toeplitz matrix of G_ij's impulse
/// response by its difference equation.
inline Matrix lifted_by_loops(const TransferMatrix& G, Eigen::Index n) {
  Matrix L = Matrix::Zero(G.outputs() * n, G.inputs() * n);
  for (int i = 0; i < G.outputs(); ++i)
    for (int j = 0; j < G.inputs(); ++j)
      L.block(i * n, j * n, n, n) =
          toeplitz_by_loops(impulse_response(G(i, j).num(), G(i, j).den(), n));
  return L;
}

}  // namespace ilc::testing
