"""The bindings against independent numpy computations of the paper's formulas (numpy_reference):
Butterworth, Markov parameters and lifted matrices, Algorithm 1 ((5), (12), (13), step 5(c)) on both
backends, (6a)-(6c), the traditional ILC (14), the design helpers of Section III, the simulation
harness and the noise estimate."""

import numpy as np
import pytest

import ilc
import numpy_reference as ref

# Achieved agreement is printed by the failing assertion; the bounds leave ~100x headroom on it.
TOL_SIGNAL = 1e-10


def close(a, b, tol):
    a, b = np.asarray(a, float), np.asarray(b, float)
    err = np.max(np.abs(a - b)) / max(1e-300, np.max(np.abs(b)))
    assert err <= tol, f"relative error {err:.3g} > {tol:g}\n ilc  {a}\n ref  {b}"


@pytest.mark.parametrize("order", range(1, 9))
@pytest.mark.parametrize("cutoff", [0.05, 0.2, 0.5, 0.9])
def test_butterworth_against_the_bilinear_transform(order, cutoff):
    h = ilc.butterworth(order, cutoff)
    num, den = ref.butterworth(order, cutoff)
    close(h.den, den, 1e-11)
    # The gain is fixed by A(1) = sum(den), which cancels for low cutoffs: both sides lose
    # about cond = sum|den| / |sum den| in relative accuracy there.
    cond = np.sum(np.abs(den)) / abs(np.sum(den))
    close(h.num, num, 1e-13 * cond + 1e-11)


def test_markov_and_lifted_against_the_difference_equation():
    rng = np.random.default_rng(3)
    for _ in range(20):
        na = rng.integers(1, 5)
        poles = rng.uniform(-0.95, 0.95, na)
        den = np.real(np.poly(poles))
        num = rng.normal(size=rng.integers(1, 5))
        G = ilc.TransferFunction(num, den)
        n = int(rng.integers(2, 30))
        close(G.markov(n), ref.markov(num, den, n), 1e-12)
        close(G.lifted(n), ref.lifted(num, den, n), 1e-12)
        u = rng.normal(size=n)
        close(G.filter(u), ref.lifted(num, den, n) @ u, 1e-12)
        close(G.filter_adjoint(u), ref.lifted(num, den, n).T @ u, 1e-12)


def paper_dense(n, rule="adaptive"):
    G = ref.lifted([0.0, 0.1], [1.0, -0.9], n)
    H = ref.lifted(*ref.butterworth(2, 0.2), n)
    return ref.DenseAlgorithm1(G, H, 1e3, 0.5, 1e4, 5e-5, 1e-6, rule=rule, kappa=0.99)


@pytest.mark.parametrize("backend", ["structured", "dense"])
@pytest.mark.parametrize("rule", ["adaptive", "fixed", "kalman"])
@pytest.mark.parametrize("n", [2, 7, 30])
def test_algorithm_1_against_dense_numpy(backend, rule, n):
    rng = np.random.default_rng(n)
    alg = ilc.KalmanIlc(ilc.make_lq(ilc.TransferFunction([0.0, 0.1], [1.0, -0.9]), ilc.paper.lq_weights(), n,
                                    backend=backend),
                        ilc.KalmanOptions(rule=rule, p0=1e4, r_n=5e-5, r_delta_d=1e-6, kappa=0.99))
    mine = paper_dense(n, rule)
    s = alg.initial_state()
    d = rng.normal(size=n)
    for k in range(8):
        y = d + ref.lifted([0.0, 0.12], [1.0, -0.88], n) @ s.u + 0.01 * rng.normal(size=n)
        applied = s.u + 0.01 * rng.normal(size=n) if k == 3 else None
        r = alg.step(s, y, applied=applied)
        want = mine.step(y, applied=applied)
        assert r.iteration == k
        close(r.kappa, want["kappa"], 1e-12)
        if rule == "fixed":
            assert r.p is None and r.r_delta is None
        else:
            close(r.p, want["p"], 1e-9)
            close(r.r_delta, want["r_delta"], 1e-9)
        close(s.u, mine.u, TOL_SIGNAL)
        close(s.z_hat, mine.z, TOL_SIGNAL)
        close(s.p, mine.p, 1e-9)
        assert r.norm_inf == np.max(np.abs(y))
        close(r.norm_2, np.linalg.norm(y), 1e-14)


def test_full_covariance_against_6abc():
    n = 10
    G = ref.lifted([0.0, 0.1], [1.0, -0.9], n)
    H = ref.lifted(*ref.butterworth(2, 0.2), n)
    i, j = np.indices((n, n))
    P0 = np.where(i == j, 1.0, 0.3 ** np.abs(i - j))
    R_n, R_dd = 5e-2 * np.eye(n), 1e-3 * np.eye(n)
    mine = ref.DenseFullCovariance(G, H, 1e3, P0, R_n, R_dd)
    alg = ilc.FullCovarianceIlc(ilc.make_lq(ilc.TransferFunction([0.0, 0.1], [1.0, -0.9]), ilc.paper.lq_weights(),
                                            n, backend="dense"), P0, R_n, R_dd)
    s = alg.initial_state()
    rng = np.random.default_rng(5)
    for k in range(5):
        y = rng.normal(size=n)
        r = alg.step(s, y)
        K = mine.step(y)
        close(r.kappa, np.trace(K) / n, 1e-12)
        close(s.u, mine.u, TOL_SIGNAL)
        close(s.z_hat, mine.z, TOL_SIGNAL)
        close(s.P, mine.P, 1e-10)


@pytest.mark.parametrize("n", [2, 9, 40])
def test_traditional_ilc_against_14(n):
    Q = (lambda H: H @ H.T)(ref.lifted(*ref.butterworth(2, 0.2), n))
    L = ref.shift(0.9, 4, n)
    alg = ilc.paper.traditional_ilc(n)
    s = alg.initial_state()
    u = np.zeros(n)
    rng = np.random.default_rng(n)
    for k in range(6):
        y = rng.normal(size=n)
        r = alg.step(s, y)
        u = ref.traditional_step(Q, L, u, y)
        assert r.kappa is None and r.p is None and r.r_delta is None
        close(s.u, u, 1e-12)
        assert s.z_hat.size == 0


def test_design_helpers_against_the_recursion():
    r_n, r_dd, p0 = 5e-5, 1e-6, 1e4
    p, ps = p0, [p0]
    for _ in range(2000):
        p = p * r_n / (p + r_n) + r_dd
        ps.append(p)
    close(ilc.p_infinity(r_n, r_dd), p, 1e-13)
    close(ilc.kappa_infinity(r_n, r_dd), p / (p + r_n), 1e-13)
    # (17) as printed: 2 r_n / r_dd under the root
    close(ilc.p_infinity_as_printed(r_n, r_dd), r_dd / 2 * (1 + np.sqrt(1 + 2 * r_n / r_dd)), 1e-15)
    for k in (0, 1, 2, 5, 17, 100):
        close(ilc.p_after(k, p0, r_n, r_dd), ps[k], 1e-10)
    kap = [q / (q + r_n) for q in ps]
    assert ilc.iterations_until_kappa_below(0.2, p0, r_n, r_dd) == next(k for k, x in enumerate(kap) if x < 0.2)
    assert ilc.iterations_until_kappa_below(0.1, p0, r_n, r_dd) is None  # below kappa_inf = 0.132
    for kinf in (0.05, 0.1, 0.5, 0.9):
        close(ilc.kappa_infinity(r_n, ilc.r_delta_d_for_kappa(r_n, kinf)), kinf, 1e-12)
    assert ilc.kappa_of(3.0, 1.0) == 0.75
    assert ilc.p_next(1.0, 1.0, 0.25) == 0.75


def test_simulate_without_noise_against_numpy():
    n, trials = 25, 6
    G_model = ilc.TransferFunction([0.0, 0.1], [1.0, -0.9])
    G0 = ([0.0, 0.12], [1.0, -0.88])
    alg = ilc.KalmanIlc(ilc.make_lq(G_model, ilc.paper.lq_weights(), n), ilc.paper.kalman_options())
    d0 = np.sin(np.arange(n) / 3.0)
    r = np.cos(np.arange(n) / 5.0)
    records = ilc.simulate(alg, ilc.TransferFunction(*G0), trials=trials, disturbance=d0, reference=r)
    mine = paper_dense(n)
    G0m = ref.lifted(*G0, n)
    for rec in records:
        z = G0m @ (mine.u + r) - r + d0   # the harness's z_k, noise-free
        want = mine.step(z)
        close(rec.report.kappa, want["kappa"], 1e-12)
        close(rec.true_norm_2, np.linalg.norm(z), 1e-9)
        close(rec.report.norm_inf, np.max(np.abs(z)), 1e-9)


def test_noise_estimate_against_pooled_variance():
    rng = np.random.default_rng(11)
    Y = rng.normal(size=(4, 50)) * 0.3 + np.sin(np.arange(50))
    e = ilc.estimate_noise_variance(list(Y))
    close(e.r_n, np.mean(np.var(Y, axis=0, ddof=1)), 1e-13)
    assert e.degrees == 50 * 3
    close(e.relative_std, np.sqrt(2 / e.degrees), 1e-15)
