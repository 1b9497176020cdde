#include "ilc/mimo_identification.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace ilc {
namespace {

// Built with += (GCC 12's -Wrestrict misfires on "(" + std::string).
std::string place(int i) {
  std::string s = "(";
  s += std::to_string(i);
  s += ")";
  return s;
}
std::string place(int i, int j) {
  std::string s = "(";
  s += std::to_string(i);
  s += ", ";
  s += std::to_string(j);
  s += ")";
  return s;
}

void require_order(int value, const std::string& what, int low) {
  if (value < low || value > 100) {
    throw InvalidArgument(what + " " + std::to_string(value) + " must be an integer in " +
                          std::to_string(low) + " .. 100");
  }
}

void require_count(std::size_t count, int expected, const std::string& what,
                   const std::string& per) {
  if (count != 1 && count != static_cast<std::size_t>(expected)) {
    throw InvalidArgument(what + " has " + std::to_string(count) + " entries, expected 1 or " +
                          std::to_string(expected) + " (one per " + per + ")");
  }
}

void require_table(const std::vector<std::vector<int>>& t, int outputs, int inputs,
                   const std::string& name, int low) {
  const std::string what = "ARX " + name;
  if (t.size() == 1 && t[0].size() == 1) {
    require_order(t[0][0], "ARX order " + name, low);
    return;
  }
  if (t.size() != static_cast<std::size_t>(outputs)) {
    throw InvalidArgument(what + " has " + std::to_string(t.size()) + " rows, expected 1 (one " +
                          name + " for every pair) or " + std::to_string(outputs) +
                          " (one per output)");
  }
  for (int i = 0; i < outputs; ++i) {
    if (t[i].size() != static_cast<std::size_t>(inputs)) {
      throw InvalidArgument(what + " row " + std::to_string(i) + " has " +
                            std::to_string(t[i].size()) + " entries, expected " +
                            std::to_string(inputs) + " (one per input)");
    }
    for (int j = 0; j < inputs; ++j) require_order(t[i][j], "ARX order " + name + place(i, j), low);
  }
}

int entry(const std::vector<std::vector<int>>& t, int i, int j) {
  return t.size() == 1 && t[0].size() == 1 ? t[0][0] : t[i][j];
}

void require_finite_columns(const Matrix& x, const char* what) {
  for (Eigen::Index j = 0; j < x.cols(); ++j)
    for (Eigen::Index t = 0; t < x.rows(); ++t)
      if (!std::isfinite(x(t, j))) {
        throw InvalidArgument(std::string(what) + " " + std::to_string(j) + " sample " +
                              std::to_string(t) + " is " + format_value(x(t, j)) +
                              ", expected a finite number");
      }
}

Eigen::Index rank_of(const Matrix& Phi) {
  Eigen::ColPivHouseholderQR<Matrix> qr(Phi);
  qr.setThreshold(1e-10);  // as identify_arx
  return qr.rank();
}

/// The regression of output i: the columns of input j start at column first[j].
struct Regression {
  Matrix Phi;
  Vector rhs;
  Eigen::Index start = 0;
  std::vector<Eigen::Index> first;
};

Regression build(const Matrix& u, const Matrix& y, const MimoArxOrders& o, int i) {
  const int m = static_cast<int>(u.cols());
  const int na = o.na_of(i);
  Regression r;
  r.start = na;
  Eigen::Index np = na;
  for (int j = 0; j < m; ++j) {
    const int nb = o.nb_of(i, j);
    r.first.push_back(np);
    np += nb;
    if (nb > 0) r.start = std::max<Eigen::Index>(r.start, o.nk_of(i, j) + nb - 1);
  }
  const Eigen::Index N = y.rows(), rows = N - r.start;
  if (rows < 2 * np) {
    throw InvalidArgument("MIMO ARX output " + std::to_string(i) + ": " + std::to_string(N) +
                          " samples give " + std::to_string(std::max<Eigen::Index>(rows, 0)) +
                          " equations, expected at least " + std::to_string(2 * np) + " for " +
                          std::to_string(np) + " parameters");
  }
  r.Phi.resize(rows, np);
  r.rhs = y.col(i).tail(rows);
  for (Eigen::Index row = 0; row < rows; ++row) {
    const Eigen::Index t = r.start + row;
    for (int l = 1; l <= na; ++l) r.Phi(row, l - 1) = -y(t - l, i);
    for (int j = 0; j < m; ++j) {
      const int nk = o.nk_of(i, j);
      for (int l = 1; l <= o.nb_of(i, j); ++l)
        r.Phi(row, r.first[j] + l - 1) = u(t - nk - l + 1, j);
    }
  }
  return r;
}

/// Why output i's regressors are rank deficient, naming the input when one is to blame.
std::string diagnose(const Regression& r, const MimoArxOrders& o, int i, int m) {
  for (int j = 0; j < m; ++j) {
    const int nb = o.nb_of(i, j);
    if (nb == 0) continue;
    const Eigen::Index rank = rank_of(r.Phi.middleCols(r.first[j], nb));
    if (rank < nb) {
      return "input " + std::to_string(j) + " does not excite the model: its " +
             std::to_string(nb) + " regressors have rank " + std::to_string(rank);
    }
  }
  for (int j = 0; j < m; ++j) {
    const int nb = o.nb_of(i, j);
    if (nb == 0) continue;
    Matrix rest(r.Phi.rows(), r.Phi.cols() - nb);
    rest << r.Phi.leftCols(r.first[j]), r.Phi.rightCols(r.Phi.cols() - r.first[j] - nb);
    if (rank_of(rest) == rest.cols()) {
      return "input " + std::to_string(j) +
             " is not excited independently of the other regressors (correlated inputs)";
    }
  }
  return "the inputs do not excite a model of these orders";
}

}  // namespace

MimoArxOrders MimoArxOrders::uniform(const ArxOrders& orders) {
  return MimoArxOrders{{orders.na}, {{orders.nb}}, {{orders.nk}}};
}

int MimoArxOrders::na_of(int output) const { return na.size() == 1 ? na[0] : na[output]; }
int MimoArxOrders::nb_of(int output, int input) const { return entry(nb, output, input); }
int MimoArxOrders::nk_of(int output, int input) const { return entry(nk, output, input); }

void MimoArxOrders::validate(int outputs, int inputs) const {
  require_count(na.size(), outputs, "ARX na", "output");
  for (std::size_t i = 0; i < na.size(); ++i)
    require_order(na[i], na.size() == 1 ? "ARX order na" : "ARX order na" + place(int(i)), 0);
  require_table(nb, outputs, inputs, "nb", 0);
  require_table(nk, outputs, inputs, "nk", 0);
  for (int i = 0; i < outputs; ++i) {
    bool any = false;
    for (int j = 0; j < inputs; ++j) any = any || nb_of(i, j) > 0;
    if (!any) {
      throw InvalidArgument("ARX output " + std::to_string(i) +
                            " has nb = 0 for every input, expected at least one input");
    }
  }
}

MimoArxResult identify_mimo_arx(const Matrix& u, const Matrix& y, const MimoArxOrders& orders) {
  if (u.cols() < 1 || y.cols() < 1) {
    throw InvalidArgument("MIMO ARX: input has " + std::to_string(u.cols()) +
                          " columns and output " + std::to_string(y.cols()) +
                          ", expected at least one of each");
  }
  if (u.rows() != y.rows()) {
    throw InvalidArgument("MIMO ARX: input has " + std::to_string(u.rows()) +
                          " samples and output " + std::to_string(y.rows()) +
                          ", expected the same length");
  }
  const int m = static_cast<int>(u.cols()), p = static_cast<int>(y.cols());
  orders.validate(p, m);
  require_finite_columns(u, "input");
  require_finite_columns(y, "output");
  const Eigen::Index N = y.rows();

  std::vector<std::vector<TransferFunction>> entries(p);
  MimoArxResult res{TransferMatrix::diagonal({TransferFunction::gain(1.0)}),
                    {},
                    Vector(p),
                    Vector(p),
                    Vector(p),
                    Matrix(),
                    {}};
  std::vector<Vector> errors(p);
  Eigen::Index common = 0;
  for (int i = 0; i < p; ++i) {
    const Regression r = build(u, y, orders, i);
    Eigen::ColPivHouseholderQR<Matrix> qr(r.Phi);
    qr.setThreshold(1e-10);  // as identify_arx: rank relative to the largest diagonal of R
    if (qr.rank() < r.Phi.cols()) {
      throw InvalidArgument("MIMO ARX output " + std::to_string(i) + ": the regressors have rank " +
                            std::to_string(qr.rank()) + ", expected " +
                            std::to_string(r.Phi.cols()) + " (" + diagnose(r, orders, i, m) + ")");
    }
    const Vector theta = qr.solve(r.rhs);
    const int na = orders.na_of(i);
    std::vector<double> den(na + 1, 1.0);
    for (int l = 1; l <= na; ++l) den[l] = theta[l - 1];
    Vector y_sim = Vector::Zero(N);
    for (int j = 0; j < m; ++j) {
      const int nb = orders.nb_of(i, j), nk = orders.nk_of(i, j);
      if (nb == 0) {
        entries[i].push_back(TransferFunction({0.0}, {1.0}));
        continue;
      }
      std::vector<double> num(static_cast<std::size_t>(nk + nb), 0.0);
      for (int l = 1; l <= nb; ++l) num[nk + l - 1] = theta[r.first[j] + l - 1];
      entries[i].push_back(TransferFunction(num, den));
      y_sim += entries[i].back().filter(u.col(j));
    }
    const Vector fitted = r.Phi * theta;
    errors[i] = r.rhs - fitted;
    res.residual_variance[i] =
        errors[i].squaredNorm() / static_cast<double>(r.Phi.rows() - r.Phi.cols());
    res.prediction_fit_percent[i] = nrmse_fit_percent(r.rhs, fitted);
    res.fit_percent[i] = nrmse_fit_percent(y.col(i), y_sim);
    res.theta.push_back(theta);
    res.equations.push_back(r.Phi.rows());
    common = i == 0 ? r.Phi.rows() : std::min(common, r.Phi.rows());
  }
  Matrix E(common, p);
  for (int i = 0; i < p; ++i) E.col(i) = errors[i].tail(common);
  res.residual_covariance = E.transpose() * E / static_cast<double>(common);
  res.model = TransferMatrix(std::move(entries));
  return res;
}

}  // namespace ilc
