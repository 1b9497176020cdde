#include "ilc/identification.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

#include "ilc/analysis.hpp"

namespace ilc {
namespace {

void require_order(int value, const std::string& what, int low, int high) {
  if (value < low || value > high) {
    throw InvalidArgument(what + " " + std::to_string(value) + " must be an integer in " +
                          std::to_string(low) + " .. " + std::to_string(high));
  }
}

void require_data(const Vector& u, const Vector& y) {
  if (u.size() != y.size()) {
    throw InvalidArgument("input has " + std::to_string(u.size()) + " samples and output " +
                          std::to_string(y.size()) + ", expected the same length");
  }
  require_signal(u, u.size(), "input");
  require_signal(y, y.size(), "output");
}

/// Least squares by column-pivoting QR; throws when Phi is rank deficient.
Vector solve_least_squares(const Matrix& Phi, const Vector& rhs, const std::string& what) {
  Eigen::ColPivHouseholderQR<Matrix> qr(Phi);
  // Rank relative to the largest diagonal entry of R, at a tolerance well above rounding.
  qr.setThreshold(1e-10);
  if (qr.rank() < Phi.cols()) {
    throw InvalidArgument(what + ": the regressors have rank " + std::to_string(qr.rank()) +
                          ", expected " + std::to_string(Phi.cols()) +
                          " (the input does not excite a model of this order)");
  }
  return qr.solve(rhs);
}

}  // namespace

void ArxOrders::validate() const {
  require_order(na, "ARX order na", 0, 100);
  require_order(nb, "ARX order nb", 1, 100);
  require_order(nk, "ARX delay nk", 0, 100);
}

double nrmse_fit_percent(const Vector& y, const Vector& y_model) {
  if (y.size() != y_model.size() || y.size() == 0) {
    throw InvalidArgument("fit: output has " + std::to_string(y.size()) + " samples and model " +
                          std::to_string(y_model.size()) + ", expected the same nonzero length");
  }
  const double spread = (y.array() - y.mean()).matrix().norm();
  if (!(spread > 0.0))
    throw InvalidArgument("fit: the output is constant, expected a varying output");
  return 100.0 * (1.0 - (y - y_model).norm() / spread);
}

ArxResult identify_arx(const Vector& u, const Vector& y, const ArxOrders& o) {
  o.validate();
  require_data(u, y);
  const Eigen::Index N = y.size();
  const Eigen::Index start = std::max<Eigen::Index>(o.na, o.nk + o.nb - 1);
  const Eigen::Index np = o.na + o.nb;
  const Eigen::Index rows = N - start;
  if (rows < 2 * np) {
    throw InvalidArgument("ARX: " + std::to_string(N) + " samples give " +
                          std::to_string(std::max<Eigen::Index>(rows, 0)) +
                          " equations, expected at least " + std::to_string(2 * np) +
                          " for na + nb = " + std::to_string(np) + " parameters");
  }
  Matrix Phi(rows, np);
  Vector rhs = y.tail(rows);
  for (Eigen::Index r = 0; r < rows; ++r) {
    const Eigen::Index t = start + r;
    for (int i = 1; i <= o.na; ++i) Phi(r, i - 1) = -y[t - i];
    for (int j = 1; j <= o.nb; ++j) Phi(r, o.na + j - 1) = u[t - o.nk - j + 1];
  }
  ArxResult res{TransferFunction::gain(1.0), Vector(), 0.0, 0.0, 0.0, rows};
  res.theta = solve_least_squares(Phi, rhs, "ARX");
  std::vector<double> num(static_cast<std::size_t>(o.nk + o.nb), 0.0), den(o.na + 1, 1.0);
  for (int i = 1; i <= o.na; ++i) den[i] = res.theta[i - 1];
  for (int j = 1; j <= o.nb; ++j) num[o.nk + j - 1] = res.theta[o.na + j - 1];
  res.model = TransferFunction(num, den);
  const Vector e = rhs - Phi * res.theta;
  res.residual_variance = e.squaredNorm() / static_cast<double>(rows - np);
  res.prediction_fit_percent = nrmse_fit_percent(rhs, Phi * res.theta);
  res.fit_percent = nrmse_fit_percent(y, res.model.filter(u));
  return res;
}

void ModelErrorOptions::validate() const {
  require_order(order, "model error FIR order", 1, 1000);
  require(std::isfinite(sigmas) && sigmas >= 0.0, "model error margin sigmas", sigmas,
          "a finite number >= 0");
}

ModelErrorModel model_error_model(const TransferFunction& G, const Vector& u, const Vector& y,
                                  const ModelErrorOptions& options) {
  options.validate();
  require_data(u, y);
  const Eigen::Index N = y.size(), m = options.order;
  if (N < 2 * m) {
    throw InvalidArgument("model error: " + std::to_string(N) + " samples, expected at least " +
                          std::to_string(2 * m) + " for a FIR of order " + std::to_string(m));
  }
  const Vector eps = y - G.filter(u);
  Matrix Phi = Matrix::Zero(N, m);
  for (Eigen::Index j = 0; j < m; ++j) Phi.col(j).tail(N - j) = u.head(N - j);
  ModelErrorModel e;
  e.fir = solve_least_squares(Phi, eps, "model error");
  e.noise_variance = (eps - Phi * e.fir).squaredNorm() / static_cast<double>(N - m);
  e.covariance = e.noise_variance * (Phi.transpose() * Phi).inverse();
  e.sigmas = options.sigmas;
  return e;
}

ModelErrorBound relative_error_bound(const ModelErrorModel& error, const TransferFunction& G,
                                     int points) {
  if (points < 2) {
    throw InvalidArgument("model error bound: points " + std::to_string(points) +
                          " must be at least 2");
  }
  const Eigen::Index m = error.fir.size();
  ModelErrorBound b{Vector(points), Vector(points), Vector(points)};
  Vector c(m), s(m);
  for (int i = 0; i < points; ++i) {
    const double w = std::numbers::pi * i / (points - 1);
    std::complex<double> ge = 0.0;
    for (Eigen::Index j = 0; j < m; ++j) {
      c[j] = std::cos(w * static_cast<double>(j));
      s[j] = std::sin(w * static_cast<double>(j));
      ge += error.fir[j] * std::complex<double>(c[j], -s[j]);
    }
    const double sd =
        std::sqrt(std::max(0.0, c.dot(error.covariance * c) + s.dot(error.covariance * s)));
    const double g = std::abs(frequency_response(G, w));
    b.frequency[i] = static_cast<double>(i) / (points - 1);
    b.relative[i] = std::abs(ge) / g;
    b.upper[i] = (std::abs(ge) + error.sigmas * sd) / g;
  }
  return b;
}

double max_in_band(const ModelErrorBound& bound, double band, bool with_margin) {
  require(std::isfinite(band) && band > 0.0 && band <= 1.0, "band", band,
          "a fraction of Nyquist in (0, 1]");
  const Vector& v = with_margin ? bound.upper : bound.relative;
  double best = 0.0;
  for (Eigen::Index i = 0; i < v.size(); ++i)
    if (bound.frequency[i] <= band) best = std::max(best, v[i]);
  return best;
}

}  // namespace ilc
