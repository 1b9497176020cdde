"""Each binding against the C++ library bit for bit: python/tests/reference.cpp runs the same
computations in C++ and prints every double exactly; here they run through `ilc` and every value
must have the same bits (compared as float.hex)."""

import numpy as np
import pytest

import ilc
from conftest import run
from scenario import APPLIED_STEP, N, STEPS, perturbation, signal


@pytest.fixture(scope="module")
def ref(reference_exe):
    out = {}
    for line in run([reference_exe]).splitlines():
        key, *values = line.split(" ")
        out[key] = [None if v == "None" else float.fromhex(v) for v in values]
    assert len(out) > 100, "the reference program printed too little"
    return out


class Checker:
    def __init__(self, ref):
        self.ref = ref
        self.seen = set()

    def __call__(self, key, values):
        if values is None or isinstance(values, (float, int)):
            values = [values]
        values = [None if v is None else float(v) for v in np.ravel(np.asarray(values, dtype=object))]
        expected = self.ref[key]
        self.seen.add(key)
        assert len(values) == len(expected), f"{key}: {len(values)} values, C++ has {len(expected)}"
        got = [None if v is None else v.hex() for v in values]
        want = [None if v is None else v.hex() for v in expected]
        assert got == want, f"{key}: differs from C++ at {[i for i, (a, b) in enumerate(zip(got, want)) if a != b]}"


@pytest.fixture
def check(ref):
    return Checker(ref)


G = ilc.TransferFunction([0.0, 0.1], [1.0, -0.9])


def test_filters_and_systems(check):
    for order, cutoff in [(2, 0.2), (4, 0.35), (1, 0.5)]:
        h = ilc.butterworth(order, cutoff)
        check(f"butterworth.{order}.num", h.num)
        check(f"butterworth.{order}.den", h.den)
    x = signal(N, 0)
    check("G.markov", G.markov(12))
    check("G.filter", G.filter(x))
    check("G.filter_adjoint", G.filter_adjoint(x))
    check("G.dc_gain", G.dc_gain())
    check("lower_toeplitz", ilc.lower_toeplitz(signal(5, 1)))
    check("zero_phase_matrix", ilc.zero_phase_matrix(ilc.paper.weight_filter(), 6))
    check("shifted_matrix", ilc.shifted_matrix(0.9, 4, 8))


@pytest.mark.parametrize("backend", ["structured", "dense"])
def test_lq_operators(check, backend):
    lq = ilc.make_lq(G, ilc.paper.lq_weights(), N, backend=backend)
    assert lq.backend == backend
    x = signal(N, 0)
    check(f"lq.{backend}.control", lq.control(x))
    check(f"lq.{backend}.solve_S", lq.solve_S(x))
    check(f"lq.{backend}.apply_G", lq.apply_G(x))
    check(f"lq.{backend}.model_error_energy", lq.model_error_energy(x))


def run_algorithm(check, key, alg):
    s = alg.initial_state()
    check_state(check, key + ".initial", s)
    for k in range(STEPS):
        y = signal(alg.samples, k)
        if k == APPLIED_STEP:
            r = alg.step(s, y, applied=s.u + perturbation(alg.samples, k))
        else:
            r = alg.step(s, y)
        check_report(check, f"{key}.report{k}", r)
    check_state(check, key + ".final", s)


def check_report(check, key, r):
    check(key + ".iteration", r.iteration)
    check(key + ".kappa", r.kappa)
    check(key + ".p", r.p)
    check(key + ".r_delta", r.r_delta)
    check(key + ".norm_inf", r.norm_inf)
    check(key + ".norm_2", r.norm_2)


def check_state(check, key, s):
    check(key + ".iteration", s.iteration)
    check(key + ".u", s.u)
    check(key + ".z_hat", s.z_hat)
    check(key + ".p", s.p)
    check(key + ".P", s.P)


@pytest.mark.parametrize("backend", ["structured", "dense"])
@pytest.mark.parametrize("rule", ["adaptive", "fixed", "kalman"])
def test_kalman_ilc(check, backend, rule):
    lq = ilc.make_lq(G, ilc.paper.lq_weights(), N, backend=backend)
    run_algorithm(check, f"kalman.{backend}.{rule}", ilc.KalmanIlc(lq, ilc.paper.kalman_options(rule)))


def test_traditional_ilc(check):
    run_algorithm(check, "traditional", ilc.paper.traditional_ilc(N))


def test_traditional_ilc_from_its_parts(check):
    # The same (14) assembled from the operator bindings instead of ilc.paper.
    Q = ilc.zero_phase_filter(ilc.butterworth(2, 0.2), N)
    L = ilc.shifted_filter(0.9, 4, n=N)
    run_algorithm(check, "traditional", ilc.TraditionalIlc(Q, L))


def test_full_covariance_ilc(check):
    m = 12
    i, j = np.indices((m, m))
    P0 = np.where(i == j, 1e4, 1.0 / (1 + np.abs(i - j)))
    lq = ilc.make_lq(G, ilc.paper.lq_weights(), m, backend="dense")
    alg = ilc.FullCovarianceIlc(lq, P0, 5e-5 * np.eye(m), 1e-6 * np.eye(m))
    run_algorithm(check, "full_covariance", alg)


def test_design_helpers(check):
    check("design.p_infinity", ilc.p_infinity(5e-5, 1e-6))
    check("design.p_infinity_as_printed", ilc.p_infinity_as_printed(5e-5, 1e-6))
    check("design.kappa_infinity", ilc.kappa_infinity(5e-5, 1e-6))
    check("design.r_delta_d_for_kappa", ilc.r_delta_d_for_kappa(5e-5, 0.1))
    check("design.p_after", ilc.p_after(7, 1e4, 5e-5, 1e-6))
    check("design.iterations_until_kappa_below", ilc.iterations_until_kappa_below(0.2, 1e4, 5e-5, 1e-6))
    check("design.kappa_of", ilc.kappa_of(3e-5, 5e-5))
    check("design.p_next", ilc.p_next(3e-5, 5e-5, 1e-6))


def test_simulate(check):
    lq = ilc.make_lq(G, ilc.paper.lq_weights(), 60)
    alg = ilc.KalmanIlc(lq, ilc.paper.kalman_options())
    records = ilc.simulate(alg, ilc.TransferFunction([0.0, 0.12], [1.0, -0.88]), trials=4,
                           disturbance=signal(60, 0), r_delta_d=1e-6, r_n=5e-5, seed=7)
    assert len(records) == 4
    for k, rec in enumerate(records):
        check_report(check, f"simulate{k}", rec.report)
        check(f"simulate{k}.true", [rec.true_norm_inf, rec.true_norm_2])


def test_noise_estimate(check):
    e = ilc.estimate_noise_variance([signal(30, 0), signal(30, 1), signal(30, 2)])
    check("noise", [e.r_n, e.degrees, e.relative_std])
    # a 2-D array's rows are the trials too
    e2 = ilc.estimate_noise_variance(np.stack([signal(30, 0), signal(30, 1), signal(30, 2)]))
    assert (e2.r_n, e2.degrees) == (e.r_n, e.degrees)


def test_every_reference_value_is_compared(ref):
    # Every line the C++ program prints is compared by one of the tests above (run again here
    # with one checker), so a quantity added there cannot go unchecked here.
    checker = Checker(ref)
    test_filters_and_systems(checker)
    for backend in ("structured", "dense"):
        test_lq_operators(checker, backend)
        for rule in ("adaptive", "fixed", "kalman"):
            test_kalman_ilc(checker, backend, rule)
    test_traditional_ilc(checker)
    test_full_covariance_ilc(checker)
    test_design_helpers(checker)
    test_simulate(checker)
    test_noise_estimate(checker)
    assert set(ref) - checker.seen == set()
