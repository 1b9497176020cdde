// The model G as a given dense lifted matrix: the dense ModelOperator of a SISO model
// (families.cpp) and of a group's block matrix (mimo_system.cpp). Private to the library.
#pragma once

#include "ilc/families.hpp"

namespace ilc::detail {

/// out = G x and out = G^T x with the lifted (square) matrix G: O(n^2) per product.
/// Asserts that G is square.
ModelOperatorPtr dense_model_operator(Matrix G);

}  // namespace ilc::detail
