// The structured backend at horizons where its block-parallel kernels run (n well above one chunk
// of src/block_filter.hpp, 16512 samples), against independent serial references:
// TransferFunction::filter / filter_adjoint for the products, and a manufactured solution for
// the solve; and the fused step of KalmanIlc against the operations one by one. The dense backend
// cannot follow to these sizes; tests/test_structured_lq.cpp checks the same operations against it
// for n <= 2000.
#include "block_filter.hpp"
#include "structured_update.hpp"
#include "testing.hpp"

namespace ilc {
namespace {

using ilc::testing::random_stable;
using ilc::testing::random_vector;
using ilc::testing::relative_error;

struct Design {
  TransferFunction G;
  LqWeights w;
};

std::vector<Design> designs(std::mt19937_64& rng) {
  std::vector<Design> d;
  Design paper{ilc::testing::paper_model(), ilc::testing::paper_weights()};
  d.push_back(paper);
  for (int order = 1; order <= 4; ++order) {
    Design r{random_stable(rng, order, order % 2 == 1, order % 2 ? 0.999 : 0.95), {}};
    r.w.zeta = order % 2 ? 1e-1 : 1e4;
    r.w.H = butterworth(order, 0.05 + 0.2 * order);
    r.w.delta_g = 0.4;
    d.push_back(r);
  }
  Design no_h{TransferFunction({0.0, 0.2}, {1.0, -0.99}), {}};
  no_h.w.zeta = 10.0;
  d.push_back(no_h);
  return d;
}

TEST(StructuredBlocks, ProductsMatchSerialFilteringAtLongHorizons) {
  std::mt19937_64 rng(20261216);
  const Eigen::Index n = 70001;
  double worst = 0.0;
  for (const Design& d : designs(rng)) {
    const LqOperatorPtr lq = make_structured_lq(d.G, d.w, n);
    const Vector x = random_vector(rng, n);
    const double e_apply = relative_error(lq->apply_G(x), d.G.filter(x));
    Vector control_ref = d.G.filter_adjoint(x);  // -zeta H H^T G^T x, three serial passes
    if (d.w.H) control_ref = d.w.H->filter(d.w.H->filter_adjoint(control_ref));
    control_ref *= -d.w.zeta;
    const double e_control = relative_error(lq->control(x), control_ref);
    const double energy_ref = d.w.delta_g * d.w.delta_g * d.G.filter(x).squaredNorm();
    const double e_energy =
        energy_ref > 0 ? std::abs(lq->model_error_energy(x) - energy_ref) / energy_ref : 0.0;
    EXPECT_LE(e_apply, 1e-13);
    EXPECT_LE(e_control, 1e-13);
    EXPECT_LE(e_energy, 1e-13);
    worst = std::max({worst, e_apply, e_control, e_energy});
  }
  std::printf("[ structured ] n 70001, products vs serial filtering: worst %.3g\n", worst);
}

// x given, v = S x = x + zeta F F^T x by serial filtering, solve_S(v) against x. The bound is the
// backward-stable one, a modest multiple of eps cond(S), cond(S) <= 1 + zeta |f|_1^2.
TEST(StructuredBlocks, SolveRecoversManufacturedSolutionsAtLongHorizons) {
  std::mt19937_64 rng(20261217);
  const Eigen::Index n = 70001;
  for (const Design& d : designs(rng)) {
    const LqOperatorPtr lq = make_structured_lq(d.G, d.w, n);
    const TransferFunction F = d.w.H ? d.G.series(*d.w.H) : d.G;
    const Vector x = random_vector(rng, n);
    const Vector v = x + d.w.zeta * F.filter(F.filter_adjoint(x));
    const double f1 = F.markov(20000).cwiseAbs().sum();
    const double cond = 1.0 + d.w.zeta * f1 * f1;
    const double err = relative_error(lq->solve_S(v), x);
    std::printf("[ structured ] n 70001, manufactured solve: %.3g (cond bound %.3g)\n", err, cond);
    EXPECT_LE(err, std::max(1e-13, 100.0 * 2.2e-16 * cond));
  }
}

// ---------------------------------------------------------------------------------------------
// The fused step (src/structured_update.hpp) against the operations one by one.
// ---------------------------------------------------------------------------------------------

/// One step of Algorithm 1 without an applied input, composed of the public operations as
/// KalmanIlc::do_step composes them for any backend: (13), then u_{k+1} and the adaptive rule's
/// r_delta.
struct Composed {
  Vector z_hat, u;
  double p = 0.0, r_delta = 0.0;
};
Composed composed_step(const LqOperator& lq, const KalmanOptions& o, const LearningState& s,
                       const Vector& z) {
  const Eigen::Index n = lq.samples();
  const double kappa = o.rule == GainRule::fixed ? o.kappa : kappa_of(s.p, o.r_n);
  const Vector innovation = kappa * (z - s.z_hat);
  Composed c;
  c.z_hat = lq.solve_S(innovation);
  c.z_hat += s.z_hat;
  c.u = lq.control(c.z_hat);
  c.r_delta = o.r_delta_d;
  if (o.rule == GainRule::adaptive)
    c.r_delta += lq.model_error_energy(c.u - s.u) / static_cast<double>(n - 1);
  c.p = o.rule == GainRule::fixed ? s.p : p_next(s.p, o.r_n, c.r_delta);
  return c;
}

/// True when the design has fused passes (G and H of order 1 .. kMaxFusedOrder).
bool fused(const Design& d) {
  return d.w.H && d.G.order() >= 1 && d.G.order() <= detail::kMaxFusedOrder &&
         d.w.H->order() >= 1 && d.w.H->order() <= detail::kMaxFusedOrder;
}

/// Runs `steps` steps of KalmanIlc from a random state, each against composed_step from the same
/// state; calls check(fused step, composed) after each.
template <class Check>
void run_against_composed(std::mt19937_64& rng, const Design& d, Eigen::Index n, GainRule rule,
                          int steps, Check check) {
  const LqOperatorPtr lq = make_structured_lq(d.G, d.w, n);
  KalmanOptions o = paper::kalman_options();
  o.rule = rule;
  o.r_delta_d = 1e-6;
  const KalmanIlc ilc(lq, o);
  LearningState s = ilc.initial_state();
  s.z_hat = random_vector(rng, n);
  s.u = random_vector(rng, n);
  StepWorkspace ws;
  for (int k = 0; k < steps; ++k) {
    const Vector z = random_vector(rng, n);
    const Composed c = composed_step(*lq, o, s, z);
    const TrialReport r = ilc.step(s, z, nullptr, ws);
    check(s, r, c);
  }
}

// Below one chunk every sample is computed serially by both, with the same operations: bit for
// bit, every rule, every design (the one without H takes the composed path).
TEST(StructuredBlocks, FusedStepIsTheOperationsOneByOneBelowOneChunk) {
  std::mt19937_64 rng(20261218);
  int fused_designs = 0;
  for (const Design& d : designs(rng)) {
    fused_designs += fused(d);
    for (const Eigen::Index n :
         {Eigen::Index{2}, Eigen::Index{3}, Eigen::Index{1000}, detail::kChunk - 1}) {
      for (const GainRule rule : {GainRule::adaptive, GainRule::fixed, GainRule::kalman}) {
        run_against_composed(rng, d, n, rule, 3,
                             [&](const LearningState& s, const TrialReport& r, const Composed& c) {
                               EXPECT_TRUE(bitwise_equal(s.z_hat, c.z_hat)) << "n " << n;
                               EXPECT_TRUE(bitwise_equal(s.u, c.u)) << "n " << n;
                               EXPECT_EQ(s.p, c.p);
                               if (rule != GainRule::fixed) {
                                 EXPECT_EQ(*r.r_delta, c.r_delta);
                               }
                             });
      }
    }
  }
  EXPECT_EQ(fused_designs, 5);  // the paper's and the four random ones
}

// Above one chunk the fused passes combine the start states of their sub-blocks once for the
// cascade: z_hat_{k+1} and u_{k+1} agree with the operations one by one to rounding. The energy
// of G du amplifies a relative difference of du by up to |G du| / |G| |du| (a du that G nearly
// annihilates), so each energy is checked against serial filtering (TransferFunction::filter) of
// its own du, and the fused one must be as accurate as the operations' one.
TEST(StructuredBlocks, FusedStepAgreesWithTheOperationsAtLongHorizons) {
  std::mt19937_64 rng(20261219);
  const Eigen::Index n = 3 * detail::kChunk + 1234;
  double worst = 0.0, worst_energy = 0.0, worst_energy_ops = 0.0;
  for (const Design& d : designs(rng)) {
    if (!fused(d)) continue;
    const LqOperatorPtr lq = make_structured_lq(d.G, d.w, n);
    const Vector z = random_vector(rng, n), z_hat = random_vector(rng, n);
    const Vector u = random_vector(rng, n);
    const double kappa = 0.37;
    Vector z_next, u_next;
    double energy = 0.0;
    ASSERT_TRUE(detail::structured_kalman_update(*lq, kappa, z, z_hat, &u, z_next, u_next, energy));
    Vector z_ops = lq->solve_S(kappa * (z - z_hat));
    z_ops += z_hat;
    const Vector u_ops = lq->control(z_ops);
    const double energy_ops = lq->model_error_energy(u_ops - u);
    const double e = std::max(relative_error(z_next, z_ops), relative_error(u_next, u_ops));
    EXPECT_LE(e, 1e-13);
    const double d2 = d.w.delta_g * d.w.delta_g;
    const double ref = d2 * d.G.filter(u_next - u).squaredNorm();
    const double ref_ops = d2 * d.G.filter(u_ops - u).squaredNorm();
    const double e_energy = std::abs(energy - ref) / ref;
    const double e_energy_ops = std::abs(energy_ops - ref_ops) / ref_ops;
    EXPECT_LE(e_energy, std::max(1e-13, 3.0 * e_energy_ops));
    worst = std::max(worst, e);
    worst_energy = std::max(worst_energy, e_energy);
    worst_energy_ops = std::max(worst_energy_ops, e_energy_ops);
  }
  std::printf(
      "[ structured ] n %ld, fused step vs operations one by one: z_hat, u %.3g; energy vs "
      "serial filtering of its du: fused %.3g, operations %.3g\n",
      static_cast<long>(n), worst, worst_energy, worst_energy_ops);
}

// The fused passes are what KalmanIlc runs for these designs, and not for the one without H.
TEST(StructuredBlocks, FusedStepIsTakenWhereTheOrdersAllowIt) {
  std::mt19937_64 rng(20261220);
  const Eigen::Index n = 5000;
  for (const Design& d : designs(rng)) {
    const LqOperatorPtr lq = make_structured_lq(d.G, d.w, n);
    const Vector z = random_vector(rng, n), z_hat = random_vector(rng, n);
    const Vector u = random_vector(rng, n);
    Vector z_next, u_next;
    double energy = -1.0;
    EXPECT_EQ(detail::structured_kalman_update(*lq, 0.5, z, z_hat, &u, z_next, u_next, energy),
              fused(d));
  }
  const LqOperatorPtr dense =
      make_lq(paper::motor_model(1), ilc::testing::paper_weights(), 50, Backend::dense);
  Vector z_next, u_next;
  double energy = 0.0;
  const Vector v = Vector::Ones(50);
  EXPECT_FALSE(detail::structured_kalman_update(*dense, 0.5, v, v, &v, z_next, u_next, energy));
}

}  // namespace
}  // namespace ilc
