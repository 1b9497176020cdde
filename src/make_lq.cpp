#include "ilc/lq.hpp"

namespace ilc {

LqOperatorPtr make_lq(const TransferFunction& G, const LqWeights& weights, Eigen::Index n,
                      Backend backend) {
  if (backend == Backend::automatic)
    backend = weights.filter_based() ? Backend::structured : Backend::dense;
  return backend == Backend::dense ? make_dense_lq(G, weights, n)
                                   : make_structured_lq(G, weights, n);
}

}  // namespace ilc
