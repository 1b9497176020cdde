// The parts of the group LQ design common to its backends: the weights' checks, the size check
// of the per-output model-error energy and the choice of backend (the backends:
// mimo_lq_dense.cpp, mimo_lq_structured.cpp).
#include "ilc/mimo_lq.hpp"

#include <cassert>
#include <string>

namespace ilc {

const TransferFunction* MimoLqWeights::filter(int input) const {
  assert(input >= 0);
  if (H.empty()) return nullptr;
  if (H.size() == 1) return &H.front();
  assert(static_cast<std::size_t>(input) < H.size());
  return &H[static_cast<std::size_t>(input)];
}

void MimoLqWeights::validate(int inputs) const {
  require_positive(zeta, "zeta");
  require_non_negative(delta_g, "delta_g");
  if (H.size() > 1 && H.size() != static_cast<std::size_t>(inputs)) {
    std::string detail = " has ";
    detail += std::to_string(H.size());
    detail += " filters, expected 0, 1 or ";
    detail += std::to_string(inputs);
    detail += " (one per input)";
    throw InvalidArgument("H", detail);
  }
}

void MimoLqOperator::model_error_energies(const Vector& du, Vector& out) const {
  require_size(du, samples(), "model_error_energies: du");
  do_model_error_energies(du, out);
  assert(out.size() == channels());
}

MimoLqOperatorPtr make_mimo_lq(const TransferMatrix& G, const MimoLqWeights& weights,
                               Eigen::Index n, Backend backend) {
  if (backend == Backend::dense) return make_dense_mimo_lq(G, weights, n);
  return make_structured_mimo_lq(G, weights, n);
}

}  // namespace ilc
