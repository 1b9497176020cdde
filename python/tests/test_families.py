"""The families of issue 11 from Python (norm-optimal, gradient, inverse, PD, model-free and the
constrained norm-optimal and Kalman-filter ILC): each step against an independent numpy
computation of its update law (family_reference.py), on several models and both backends; the
model-free protocol against gradient ILC with the true plant on a loop simulated in numpy; the
constrained optimum against the KKT conditions checked in numpy; errors, state round trips and
the check maps."""

import pickle
import re

import numpy as np
import pytest

import ilc
from family_reference import (box, butterworth, gradient, kkt_violation, lifted, norm_optimal,
                              pd_matrix, stable_inverse, zero_phase)

N = 40
G19 = ilc.TransferFunction([0.0, 0.1], [1.0, -0.9])
MODELS = {
    "paper19": ([0.0, 0.1], [1.0, -0.9]),
    # Lightly damped second order with a delay of 2 samples.
    "resonant_delay2": ([0.0, 0.0, 0.05, 0.03], [1.0, -1.7, 0.9]),
    # Direct feedthrough, minimum phase.
    "feedthrough": ([0.6, 0.2], [1.0, -0.5]),
}
NMP = {
    # A zero at 1.5 (outside the unit circle) and a delay of 1.
    "nmp1": ([0.0, 1.0, -1.5], [1.0, -0.7]),
    # Zeros at 2 and 0.5, delay 2, second-order poles.
    "nmp2": ([0.0, 0.0, 0.4, -1.0, 0.4], [1.0, -1.2, 0.5]),
}
BACKENDS = ["dense", "structured"]


def close(a, b, tol=1e-9):
    """|a - b|_inf <= tol max(1, |b|_inf)."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    scale = max(1.0, np.abs(b).max())
    err = np.abs(a - b).max()
    assert err <= tol * scale, f"|a - b|_inf = {err:g} > {tol:g} * {scale:g}"


def signals(seed, n=N):
    rng = np.random.default_rng(seed)
    return rng.standard_normal(n), rng.standard_normal(n) * 0.3, rng.standard_normal(n) * 0.3


def state_with(u, k=3):
    return ilc.LearningState(iteration=k, u=u)


# ---- norm-optimal ------------------------------------------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("model", list(MODELS))
@pytest.mark.parametrize("W, rho, lam, H", [(1.0, 0.0, 1.0, None), (2.0, 0.3, 0.5, None),
                                             (5.0, 0.1, 0.01, (2, 0.3))])
def test_norm_optimal_step_is_the_closed_form(backend, model, W, rho, lam, H):
    num, den = MODELS[model]
    G = lifted(num, den, N)
    opts = ilc.NormOptimalOptions(error_weight=W, input_weight=rho, change_weight=lam,
                                  weight_filter=ilc.butterworth(*H) if H else None)
    alg = ilc.NormOptimalIlc(ilc.TransferFunction(num, den), opts, N, backend=backend)
    assert alg.name == "norm_optimal" and alg.backend == backend and alg.samples == N
    z, u, applied = signals(1)
    Wu_inv = None
    if H:
        b, a = butterworth(*H)
        Hl = lifted(b, a, N)
        Wu_inv = Hl @ Hl.T
    for use_applied in (False, True):
        s = state_with(u)
        rep = alg.step(s, z, applied if use_applied else None)
        ref = norm_optimal(G, applied if use_applied else u, -z, W, rho, lam, Wu_inv)
        close(s.u, ref, 1e-8)
        assert s.iteration == 4 and rep.iteration == 3 and rep.kappa is None
        assert rep.solver_iterations is None and not rep.adjoint_trial
        assert rep.norm_2 == pytest.approx(np.linalg.norm(z), rel=1e-15)


def test_norm_optimal_limits_no_learning_and_the_inverse():
    num, den = MODELS["feedthrough"]
    G = lifted(num, den, N)
    z, u, _ = signals(2)
    tf = ilc.TransferFunction(num, den)
    # lambda -> infinity: u_{k+1} -> u_k.
    s = state_with(u)
    ilc.NormOptimalIlc(tf, ilc.NormOptimalOptions(change_weight=1e12), N).step(s, z)
    close(s.u, u, 1e-10)
    # rho = 0, lambda -> 0: u_{k+1} -> u_k + G^-1 e_k.
    s = state_with(u)
    ilc.NormOptimalIlc(tf, ilc.NormOptimalOptions(change_weight=1e-10), N).step(s, z)
    close(s.u, u + np.linalg.solve(G, -z), 1e-7)


# ---- gradient ----------------------------------------------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("model", list(MODELS))
@pytest.mark.parametrize("rule, beta, q", [("fixed", 0.7, False), ("steepest", 1.0, False),
                                           ("fixed", 1.3, True), ("steepest", 1.0, True)])
def test_gradient_step_is_u_plus_beta_GT_e(backend, model, rule, beta, q):
    num, den = MODELS[model]
    G = lifted(num, den, N)
    op = ilc.make_model_operator(ilc.TransferFunction(num, den), N, backend)
    assert op.backend == backend
    close(op.apply(np.arange(N, dtype=float)), G @ np.arange(N), 1e-12)
    close(op.apply_adjoint(np.arange(N, dtype=float)), G.T @ np.arange(N), 1e-12)
    Q = None
    if q:
        Q = (ilc.matrix_operator(ilc.zero_phase_matrix(ilc.butterworth(2, 0.2), N)) if backend == "dense"
             else ilc.zero_phase_filter(ilc.butterworth(2, 0.2), N))
    alg = ilc.GradientIlc(op, ilc.GradientOptions(rule=rule, beta=beta), Q)
    assert alg.name == "gradient" and alg.options.rule == rule
    z, u, applied = signals(3)
    s = state_with(u)
    alg.step(s, z, applied)
    ref = gradient(G, applied, -z, beta if rule == "fixed" else None,
                   zero_phase(2, 0.2, N) if q else None)
    close(s.u, ref, 1e-10)


def test_gradient_is_monotonic_below_two_over_the_squared_norm():
    num, den = MODELS["resonant_delay2"]
    G = lifted(num, den, N)
    bound = 2.0 / np.linalg.norm(G, 2) ** 2
    tf = ilc.TransferFunction(num, den)
    d = np.sin(np.linspace(0, 3, N))
    for factor, monotonic in ((0.9, True), (1.1, False)):
        alg = ilc.GradientIlc(ilc.make_model_operator(tf, N), ilc.GradientOptions(beta=factor * bound))
        s = alg.initial_state()
        norms = []
        for _ in range(300):
            z = G @ s.u + d
            norms.append(np.linalg.norm(z))
            alg.step(s, z)
        grows = any(b > a * (1 + 1e-12) for a, b in zip(norms, norms[1:]))
        assert grows != monotonic, (factor, norms[:3], norms[-3:])


# ---- inverse -----------------------------------------------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("model", list(NMP) + ["paper19", "resonant_delay2"])
def test_inverse_step_uses_the_stable_inverse(backend, model):
    num, den = {**MODELS, **NMP}[model]
    Ginv, d, m = stable_inverse(num, den, N)
    G = lifted(num, den, N)
    inv = ilc.make_stable_inverse(ilc.TransferFunction(num, den), N, backend)
    assert (inv.delay, inv.nonminimum_phase_zeros, inv.backend) == (d, m, backend)
    x = np.cos(0.3 * np.arange(N))
    close(inv.apply(x), Ginv @ x, 1e-9)
    # (G G^+ e)(t) = e(t) for t >= d + m: the property the inverse is built for.
    close((G @ inv.apply(x))[d + m:], x[d + m:], 1e-9)
    Q = ilc.zero_phase_filter(ilc.butterworth(2, 0.3), N)
    for q in (None, Q):
        alg = ilc.InverseIlc(inv, 0.6, q)
        assert alg.name == "inverse" and alg.gain == 0.6
        z, u, applied = signals(4)
        s = state_with(u)
        alg.step(s, z)
        ref = u + 0.6 * Ginv @ (-z)
        close(s.u, ref if q is None else zero_phase(2, 0.3, N) @ ref, 1e-9)


def test_inverse_ilc_converges_on_a_non_minimum_phase_plant():
    num, den = NMP["nmp1"]
    G = lifted(num, den, N)
    alg = ilc.InverseIlc(ilc.make_stable_inverse(ilc.TransferFunction(num, den), N), 1.0)
    d = np.sin(np.linspace(0, 2 * np.pi, N))
    s = alg.initial_state()
    for _ in range(3):
        alg.step(s, G @ s.u + d)
    z = G @ s.u + d
    # Only the first d + m = 2 samples cannot be reached.
    assert np.abs(z[2:]).max() < 1e-9 * np.abs(d).max()


# ---- PD ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kp, kd, s", [(0.8, 0.0, 1), (0.5, 0.3, 2), (0.4, -0.2, 0), (0.3, 0.6, -2)])
def test_pd_step_is_u_plus_L_e(backend, kp, kd, s):
    L = pd_matrix(kp, kd, s, N)
    z, u, applied = signals(5)
    for q in (False, True):
        Q = None
        if q:
            Q = (ilc.matrix_operator(ilc.zero_phase_matrix(ilc.butterworth(2, 0.2), N)) if backend == "dense"
                 else ilc.zero_phase_filter(ilc.butterworth(2, 0.2), N))
        alg = ilc.PdIlc(ilc.PdOptions(kp=kp, kd=kd, shift=s), N, backend, Q)
        assert alg.name == "pd" and alg.options.shift == s
        st = state_with(u)
        alg.step(st, z, applied)
        ref = applied + L @ (-z)
        close(st.u, zero_phase(2, 0.2, N) @ ref if q else ref, 1e-12)


# ---- model-free --------------------------------------------------------------------------------

def test_model_free_equals_gradient_with_the_true_plant_on_an_lti_loop():
    """The loop z = P u + d (LTI, noise-free, repeating d) simulated in numpy: the model-free
    protocol's u_{k+1} is gradient ILC's with the true P, the phases visible on the way."""
    num, den = MODELS["resonant_delay2"]
    P = lifted(num, den, N)
    d = 0.5 * np.sin(np.linspace(0, 2 * np.pi, N)) + 0.1
    alpha, beta = 0.3, 1.5
    mf = ilc.ModelFreeIlc(N, ilc.ModelFreeOptions(alpha=alpha, step=beta))
    gr = ilc.GradientIlc(ilc.make_model_operator(ilc.TransferFunction(num, den), N),
                         ilc.GradientOptions(beta=beta))
    assert mf.name == "model_free"
    s, g = mf.initial_state(), gr.initial_state()
    for k in range(6):
        assert ilc.ModelFreeIlc.phase(s) == "nominal" and s.iteration == k
        assert s.nominal_u.size == 0 and s.nominal_z.size == 0
        u_k = s.u.copy()
        z = P @ u_k + d
        rep = mf.step(s, z)
        assert rep.iteration == k and not rep.adjoint_trial
        assert ilc.ModelFreeIlc.phase(s) == "adjoint" and s.iteration == k
        np.testing.assert_array_equal(s.nominal_u, u_k)
        np.testing.assert_array_equal(s.nominal_z, z)
        close(s.u, u_k - alpha * z[::-1], 1e-15)
        z_adj = P @ s.u + d
        rep = mf.step(s, z_adj)
        assert rep.adjoint_trial and rep.iteration == k and s.iteration == k + 1
        gr.step(g, P @ g.u + d)
        close(s.u, g.u, 1e-12)
        close(s.u, gradient(P, u_k, -z, beta), 1e-12)


def test_model_free_refuses_a_step_in_the_wrong_phase_and_leaves_the_state():
    mf = ilc.ModelFreeIlc(N, ilc.ModelFreeOptions(alpha=0.5, step=1.0))
    s = mf.initial_state()
    before = s.copy()
    with pytest.raises(ValueError, match=r"^model_free: trial 0 is a nominal trial, got the "
                                         r"measurement of an adjoint trial$"):
        mf.step_adjoint(s, np.ones(N))
    assert s == before
    mf.step_nominal(s, np.ones(N))
    waiting = s.copy()
    with pytest.raises(ValueError, match=r"^model_free: trial 0 waits for its adjoint trial, got "
                                         r"the measurement of a nominal trial$"):
        mf.step_nominal(s, np.ones(N))
    assert s == waiting
    edited = s.u.copy()
    edited[7] += 0.25
    with pytest.raises(ValueError, match=r"^model_free: the adjoint trial of trial 0 applied .* at "
                                         r"sample 7 instead of the adjoint input .*lower alpha\)$"):
        mf.step_adjoint(s, np.ones(N), edited)
    assert s == waiting
    rep = mf.step_adjoint(s, np.ones(N), s.u.copy())  # the adjoint input, unchanged: accepted
    assert rep.adjoint_trial and s.iteration == 1 and ilc.ModelFreeIlc.phase(s) == "nominal"


def test_model_free_state_round_trips_in_both_phases():
    mf = ilc.ModelFreeIlc(N, ilc.ModelFreeOptions(alpha=0.5, step=0.8))
    z1, z2, _ = signals(6)
    s = mf.initial_state()
    mf.step(s, z1)
    for copy in (pickle.loads(pickle.dumps(s)), s.copy(),
                 ilc.LearningState(iteration=s.iteration, u=s.u, nominal_u=s.nominal_u,
                                   nominal_z=s.nominal_z)):
        assert copy == s and ilc.ModelFreeIlc.phase(copy) == "adjoint"
        mf.validate(copy)
        mf.step(copy, z2)
        t = s.copy()
        mf.step(t, z2)
        assert copy == t
        np.testing.assert_array_equal(copy.u, t.u)
    # A view of nominal_z taken while waiting keeps its values across the adjoint step.
    view = s.nominal_z
    assert not view.flags.writeable
    mf.step(s, z2)
    np.testing.assert_array_equal(view, z1)
    assert s.nominal_z.size == 0
    # Only one of the two nominal members is refused with the library's message.
    bad = ilc.LearningState(u=np.zeros(N), nominal_u=np.zeros(N))
    with pytest.raises(ValueError, match=r"nominal_u and nominal_z must both be set"):
        mf.step(bad, z1)


@pytest.mark.parametrize("make", [
    lambda: ilc.KalmanIlc(ilc.make_lq(G19, ilc.LqWeights(), N), ilc.KalmanOptions()),
    lambda: ilc.ConstrainedNormOptimalIlc(G19, N),
    lambda: ilc.ConstrainedKalmanIlc(G19, ilc.LqWeights(), N),
    lambda: ilc.NormOptimalIlc(G19, ilc.NormOptimalOptions(), N),
    lambda: ilc.GradientIlc(ilc.make_model_operator(G19, N)),
    lambda: ilc.InverseIlc(ilc.make_stable_inverse(G19, N)),
    lambda: ilc.PdIlc(ilc.PdOptions(), N),
])
def test_other_algorithms_refuse_a_state_waiting_for_an_adjoint_trial(make):
    """A state of the algorithm's own with the model-free members set is refused (ValueError,
    the state unchanged), as LearningAlgorithm.validate promises for unused members."""
    alg = make()
    waiting = alg.initial_state()
    alg.step(waiting, np.ones(N))
    waiting.nominal_u = np.zeros(N)
    waiting.nominal_z = np.ones(N)
    before = waiting.copy()
    try:
        alg.step(waiting, np.ones(N))
    except ValueError:
        assert waiting == before
        return
    raise AssertionError(f"{alg.name} stepped a state that waits for an adjoint trial")


# ---- constrained -------------------------------------------------------------------------------

def norm_optimal_gradient(G, u, u_k, e_k, W, rho, lam):
    """dJ/du of W |e_k - G (u - u_k)|^2 + rho |u|^2 + lambda |u - u_k|^2."""
    return 2 * (-W * G.T @ (e_k - G @ (u - u_k)) + rho * u + lam * (u - u_k))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("model", ["paper19", "resonant_delay2"])
@pytest.mark.parametrize("bounds", [dict(u_min=-0.4, u_max=0.5), dict(du_max=0.05),
                                    dict(u_min=-0.3, u_max=0.45, du_max=0.2)])
def test_constrained_norm_optimal_satisfies_kkt_and_the_bounds(backend, model, bounds):
    num, den = MODELS[model]
    G = lifted(num, den, N)
    W, rho, lam = 4.0, 0.05, 0.5
    alg = ilc.ConstrainedNormOptimalIlc(
        ilc.TransferFunction(num, den), N, ilc.NormOptimalWeights(error_weight=W, input_weight=rho,
                                                                  change_weight=lam),
        ilc.InputConstraints(**bounds), backend)
    assert alg.name == "norm_optimal" and alg.constraints.u_max == bounds.get("u_max")
    rng = np.random.default_rng(7)
    applied = np.clip(0.2 * rng.standard_normal(N), -0.29, 0.44)
    z = 3.0 * np.sin(np.linspace(0, 4, N))  # large: the unconstrained step leaves the box
    s = state_with(np.zeros(N))
    rep = alg.step(s, z, applied)
    lo, hi = box(applied, **bounds)
    u = s.u.copy()
    assert np.all(u >= lo) and np.all(u <= hi)
    active = int(np.sum((u == lo) | (u == hi)))
    assert active > 0 and rep.active_constraints == active
    assert rep.solver_iterations > 0 and rep.solver_residual <= 1e-9
    grad = norm_optimal_gradient(G, u, applied, -z, W, rho, lam)
    scale = np.abs(2 * (W * G.T @ G + (rho + lam) * np.eye(N))).sum(1).max() * np.abs(u).max()
    assert kkt_violation(grad, u, lo, hi) <= 1e-7 * scale
    lo2, hi2 = ilc.InputConstraints(**bounds).box(applied)
    np.testing.assert_array_equal(lo2, lo)
    np.testing.assert_array_equal(hi2, hi)


@pytest.mark.parametrize("backend", BACKENDS)
def test_constrained_norm_optimal_without_active_bounds_is_the_closed_form(backend):
    num, den = MODELS["resonant_delay2"]
    G = lifted(num, den, N)
    z, u, _ = signals(8)
    alg = ilc.ConstrainedNormOptimalIlc(ilc.TransferFunction(num, den), N,
                                        ilc.NormOptimalWeights(error_weight=2.0, input_weight=0.1),
                                        ilc.InputConstraints(u_min=-100, u_max=100), backend)
    s = state_with(u)
    rep = alg.step(s, z)
    close(s.u, norm_optimal(G, u, -z, 2.0, 0.1, 1.0), 1e-9)
    assert rep.solver_iterations == 0 and rep.active_constraints == 0 and rep.solver_residual == 0


@pytest.mark.parametrize("backend", BACKENDS)
def test_constrained_norm_optimal_with_a_weight_filter_satisfies_kkt(backend):
    # W_u^-1 = H H^T on the input and the change weight: the gradient of the weighted criterion,
    # with W_u formed by numpy, vanishes off the bounds and has the multipliers' signs on them.
    num, den = MODELS["paper19"]
    G = lifted(num, den, N)
    H = ilc.butterworth(2, 0.3)
    b, a = butterworth(2, 0.3)  # the reference design, not the library's
    Hl = lifted(b, a, N)
    Wu = np.linalg.inv(Hl @ Hl.T)
    W, rho, lam = 4.0, 0.05, 0.5
    weights = ilc.NormOptimalWeights(error_weight=W, input_weight=rho, change_weight=lam,
                                     weight_filter=H)
    assert weights.weight_filter is not None
    alg = ilc.ConstrainedNormOptimalIlc(ilc.TransferFunction(num, den), N, weights,
                                        ilc.InputConstraints(u_min=-0.4, u_max=0.5), backend)
    z = 3.0 * np.sin(np.linspace(0, 4, N))
    s = state_with(np.zeros(N))
    rep = alg.step(s, z)
    u = s.u.copy()
    lo, hi = np.full(N, -0.4), np.full(N, 0.5)
    assert rep.active_constraints > 0 and rep.solver_residual <= 1e-9
    grad = 2 * (-W * G.T @ (-z - G @ u) + rho * Wu @ u + lam * Wu @ u)
    scale = np.abs(2 * (W * G.T @ G + (rho + lam) * Wu)).sum(1).max() * np.abs(u).max()
    assert kkt_violation(grad, u, lo, hi) <= 1e-7 * scale


@pytest.mark.parametrize("backend", BACKENDS)
def test_constrained_kalman_satisfies_kkt_and_equals_kalman_without_active_bounds(backend):
    num, den = MODELS["paper19"]
    tf = ilc.TransferFunction(num, den)
    G = lifted(num, den, N)
    zeta = 50.0
    weights = ilc.LqWeights(zeta=zeta)
    options = ilc.KalmanOptions(rule="adaptive", p0=1.0, r_n=0.1, r_delta_d=1e-3)
    d = 2.0 * np.sin(np.linspace(0, 3, N))
    bounds = ilc.InputConstraints(u_min=-1.5, u_max=1.5, du_max=0.6)
    con = ilc.ConstrainedKalmanIlc(tf, weights, N, options, bounds, backend)
    free = ilc.ConstrainedKalmanIlc(tf, weights, N, options, ilc.InputConstraints(u_max=1e6), backend)
    kal = ilc.KalmanIlc(ilc.make_lq(tf, weights, N, backend), options)
    s, f, k = con.initial_state(), free.initial_state(), kal.initial_state()
    saw_active = False
    for _ in range(4):
        z_hat, applied = s.z_hat.copy(), s.u.copy()
        z = G @ applied + d
        rep = con.step(s, z)
        kappa = rep.kappa
        d_hat = z_hat + kappa * (z - z_hat) - G @ applied
        lo, hi = box(applied, -1.5, 1.5, 0.6)
        u = s.u.copy()
        assert np.all(u >= lo) and np.all(u <= hi)
        grad = 2 * (zeta * G.T @ (d_hat + G @ u) + u)
        scale = np.abs(2 * (zeta * G.T @ G + np.eye(N))).sum(1).max() * max(np.abs(u).max(), 1e-300)
        assert kkt_violation(grad, u, lo, hi) <= 1e-7 * scale
        close(s.z_hat, d_hat + G @ u, 1e-12)
        assert rep.active_constraints == int(np.sum((u == lo) | (u == hi)))
        saw_active |= rep.active_constraints > 0
        assert rep.solver_residual <= 1e-9
        # Without active bounds: KalmanIlc's step ((12), (13)).
        zf = G @ f.u + d
        rf = free.step(f, zf)
        rk = kal.step(k, zf)
        assert rf.active_constraints == 0 and (rf.kappa, rf.p, rf.r_delta) == pytest.approx(
            (rk.kappa, rk.p, rk.r_delta), rel=1e-9)
        close(f.u, k.u, 1e-9)
        close(f.z_hat, k.z_hat, 1e-9)
    assert saw_active


def test_box_constrained_lq_solves_the_qp():
    num, den = MODELS["paper19"]
    G = lifted(num, den, N)
    qp = ilc.BoxConstrainedLq.from_weights(ilc.TransferFunction(num, den), ilc.LqWeights(zeta=10.0),
                                           N, "structured", ilc.QpOptions(tolerance=1e-10))
    dist = np.cos(np.linspace(0, 3, N))
    lo, hi = np.full(N, -0.5), np.full(N, 0.5)
    u, summary = qp.solve(dist, lo, hi)
    assert summary.converged and summary.residual <= 1e-10 and summary.active > 0
    grad = 2 * (10.0 * G.T @ (dist + G @ u) + u)
    assert kkt_violation(grad, u, lo, hi) <= 1e-7 * np.abs(2 * (10 * G.T @ G + np.eye(N))).sum(1).max()


# ---- errors ------------------------------------------------------------------------------------

@pytest.mark.parametrize("make, message", [
    (lambda: ilc.NormOptimalIlc(G19, ilc.NormOptimalOptions(error_weight=0), N),
     "error_weight 0 must be a finite number > 0"),
    (lambda: ilc.NormOptimalIlc(G19, ilc.NormOptimalOptions(input_weight=-1), N),
     "input_weight -1 must be a finite number >= 0"),
    (lambda: ilc.NormOptimalIlc(G19, ilc.NormOptimalOptions(change_weight=0), N),
     "change_weight 0 must be > 0 when input_weight is 0 (input_weight + change_weight > 0)"),
    (lambda: ilc.NormOptimalIlc(G19, ilc.NormOptimalOptions(), N, backend="fast"),
     "backend 'fast' is not known, expected auto, dense or structured"),
    (lambda: ilc.GradientIlc(ilc.make_model_operator(G19, N), ilc.GradientOptions(beta=-1)),
     "step -1 must be a finite number > 0"),
    (lambda: ilc.GradientOptions(rule="newton"), "rule 'newton' is not known, expected fixed or steepest"),
    (lambda: ilc.GradientIlc(ilc.make_model_operator(G19, N), ilc.GradientOptions(),
                             ilc.zero_phase_filter(ilc.butterworth(2, 0.2), N + 1)), "q_filter has 41 samples, expected 40"),
    (lambda: ilc.make_model_operator(G19, 1), "samples n 1 must be at least 2"),
    (lambda: ilc.InverseIlc(ilc.make_stable_inverse(G19, N), 0.0), "gain 0 must be a finite number > 0"),
    (lambda: ilc.make_stable_inverse(ilc.TransferFunction([0.0, 1.0, -1.0], [1.0]), N),
     "inverse: model zero 1 (|z| 1) is on the unit circle, expected zeros off |z| = 1 (no stable inverse exists)"),
    (lambda: ilc.PdIlc(ilc.PdOptions(shift=5), 5), "shift 5 must be in (-5, 5) (|shift| < samples)"),
    (lambda: ilc.PdIlc(ilc.PdOptions(kp=0, kd=0), N), "kp 0 and kd 0: expected at least one nonzero gain"),
    (lambda: ilc.ModelFreeIlc(N, ilc.ModelFreeOptions(alpha=0)), "alpha 0 must be a finite number > 0"),
    (lambda: ilc.ModelFreeIlc(N, ilc.ModelFreeOptions(step=float("nan"))), "step nan must be a finite number > 0"),
    (lambda: ilc.ConstrainedNormOptimalIlc(G19, N, constraints=ilc.InputConstraints(u_min=2, u_max=1)),
     "u_min 2 must be < u_max 1"),
    (lambda: ilc.ConstrainedNormOptimalIlc(G19, N, constraints=ilc.InputConstraints(du_max=0)),
     "du_max 0 must be a finite number > 0"),
    (lambda: ilc.ConstrainedNormOptimalIlc(G19, N, options=ilc.QpOptions(tolerance=0)),
     "tolerance 0 must be a finite number > 0"),
    (lambda: ilc.ConstrainedKalmanIlc(G19, ilc.LqWeights(), N, ilc.KalmanOptions(r_n=-1)),
     "r_n -1 must be a finite variance > 0"),
])
def test_bad_arguments_raise_with_the_library_message(make, message):
    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        make()


@pytest.mark.parametrize("alg", [
    ilc.NormOptimalIlc(G19, ilc.NormOptimalOptions(), N),
    ilc.GradientIlc(ilc.make_model_operator(G19, N)),
    ilc.InverseIlc(ilc.make_stable_inverse(G19, N)),
    ilc.PdIlc(ilc.PdOptions(), N),
    ilc.ModelFreeIlc(N),
    ilc.ConstrainedNormOptimalIlc(G19, N, constraints=ilc.InputConstraints(u_max=1)),
    ilc.ConstrainedKalmanIlc(G19, ilc.LqWeights(), N, constraints=ilc.InputConstraints(u_max=1)),
], ids=lambda a: a.name)
def test_bad_signals_leave_the_state_and_it_round_trips(alg):
    s = alg.initial_state()
    alg.step(s, np.linspace(-1, 1, N))
    before = s.copy()
    with pytest.raises(ValueError, match=r"has 39 samples, expected 40"):
        alg.step(s, np.zeros(N - 1))
    z = np.zeros(N)
    z[3] = np.nan
    with pytest.raises(ValueError, match=r"sample 3 is nan"):
        alg.step(s, z)
    assert s == before
    restored = pickle.loads(pickle.dumps(s))
    assert restored == s
    alg.validate(restored)
    r1, r2 = alg.step(s, np.ones(N)), alg.step(restored, np.ones(N))
    assert r1 == r2 and restored == s
    assert pickle.loads(pickle.dumps(r1)) == r1


def test_report_fields_pickle_and_compare():
    r = ilc.TrialReport(iteration=2, norm_2=1.0, solver_iterations=12, solver_residual=3e-10,
                        active_constraints=4, adjoint_trial=True)
    assert pickle.loads(pickle.dumps(r)) == r
    assert r != ilc.TrialReport(iteration=2, norm_2=1.0, solver_iterations=12, solver_residual=3e-10,
                                active_constraints=5, adjoint_trial=True)
    assert "active_constraints=4" in repr(r) and "adjoint_trial=True" in repr(r)
    # A report pickled before these fields (six of them) still loads.
    old = ilc.TrialReport.__new__(ilc.TrialReport)
    old.__setstate__((1, None, None, None, 0.5, 0.25))
    assert old == ilc.TrialReport(iteration=1, norm_inf=0.5, norm_2=0.25)


# ---- check maps --------------------------------------------------------------------------------

def test_family_maps_are_the_lifted_formulas():
    n = 30
    num, den = MODELS["paper19"]
    pnum, pden = [0.0, 0.12], [1.0, -0.85]  # the "true" plant differs from the model
    G, P = lifted(num, den, n), lifted(pnum, pden, n)
    tf, ptf = ilc.TransferFunction(num, den), ilc.TransferFunction(pnum, pden)
    Q = zero_phase(2, 0.3, n)
    I = np.eye(n)
    close(ilc.lifted_trial_map(ilc.GradientMap(tf, beta=0.8, Hq=ilc.butterworth(2, 0.3)), ptf, n),
          Q @ (I - 0.8 * G.T @ P), 1e-10)
    close(ilc.lifted_trial_map(ilc.PdMap(kp=0.6, kd=0.2, shift=1), ptf, n), I - pd_matrix(0.6, 0.2, 1, n) @ P,
          1e-12)
    Ginv, _, _ = stable_inverse(num, den, n)
    close(ilc.lifted_trial_map(ilc.InverseMap(tf, gamma=0.5), ptf, n), I - 0.5 * Ginv @ P, 1e-9)
    W, rho, lam = 3.0, 0.2, 0.8
    c = rho + lam
    r, M = rho / c, (W / c) * G.T
    S = I + G @ M
    T = (1 - r) * I - M @ np.linalg.solve(S, P - r * G)
    close(ilc.lifted_trial_map(ilc.NormOptimalMap(tf, error_weight=W, input_weight=rho, change_weight=lam),
                               ptf, n), T, 1e-9)
    # Without Q the gradient law is u_{k+1} = u_k + B z_k: check reports the error's map
    # E = I - 0.8 P G^T on the samples t >= 1 (the true plant's delay), the input's map beside it.
    rep = ilc.analyse_trial_map(ilc.GradientMap(tf, beta=0.8), ptf, n, "lifted")
    assert (rep.map, rep.error_from) == ("error", 1)
    E = (I - 0.8 * P @ G.T)[1:, 1:]
    assert rep.rho == pytest.approx(np.abs(np.linalg.eigvals(E)).max(), rel=1e-9)
    assert rep.norm == pytest.approx(np.linalg.norm(E, 2), rel=1e-9)
    assert rep.input_rho == pytest.approx(np.abs(np.linalg.eigvals(I - 0.8 * G.T @ P)).max(), rel=1e-9)
    assert rep.input_norm == pytest.approx(np.linalg.norm(I - 0.8 * G.T @ P, 2), rel=1e-9)
    assert rep.rho < rep.input_rho == pytest.approx(1.0)
    w = 0.7
    g, p = ilc.frequency_response(tf, w), ilc.frequency_response(ptf, w)
    assert ilc.trial_map_response(ilc.InverseMap(tf, gamma=0.5), ptf, w) == pytest.approx(1 - 0.5 * p / g)
    assert ilc.trial_map_response(ilc.PdMap(kp=0.6, kd=0.2, shift=1), ptf, w) == pytest.approx(
        1 - np.exp(1j * w) * (0.8 - 0.2 * np.exp(-1j * w)) * p)
    with pytest.raises(TypeError, match=r"expected a KalmanMap, TraditionalMap, NormOptimalMap, "
                                        r"GradientMap, InverseMap or PdMap"):
        ilc.analyse_trial_map(42, ptf, n)


# ---- job files ---------------------------------------------------------------------------------

FAMILY_JOB = """\
samples: 40
axes:
  - name: no
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: norm_optimal
    error_weight: 3
    input_weight: 0.1
    change_weight: 0.5
    weight_filter: {order: 2, cutoff: 0.3}
    backend: dense
  - name: gr
    model: {num: [0.0, 0.1], den: [1.0, -0.9]}
    algorithm: gradient
    step: steepest
    q_filter: {order: 2, cutoff: 0.2}
  - name: inv
    model: {num: [0.0, 1.0, -1.5], den: [1.0, -0.7]}
    algorithm: inverse
    gain: 0.4
  - name: pd
    algorithm: pd
    kp: 0.5
    kd: 0.2
    shift: 2
    u_max: 0.3
"""


def test_job_families_build_the_library_algorithms():
    """Job.algorithm / Job.learner on the families' keys (parsed by the tool's job parser) step
    as the algorithm built here from the same keys; Job.axis shows the keys."""
    job = ilc.Job.parse(FAMILY_JOB)
    assert job.warnings == []
    G = ilc.TransferFunction([0.0, 0.1], [1.0, -0.9])
    by_hand = {
        "no": ilc.NormOptimalIlc(G, ilc.NormOptimalOptions(error_weight=3, input_weight=0.1, change_weight=0.5,
                                                           weight_filter=ilc.butterworth(2, 0.3)), N, "dense"),
        "gr": ilc.GradientIlc(ilc.make_model_operator(G, N), ilc.GradientOptions(rule="steepest"),
                              ilc.zero_phase_filter(ilc.butterworth(2, 0.2), N)),
        "inv": ilc.InverseIlc(ilc.make_stable_inverse(ilc.TransferFunction([0.0, 1.0, -1.5], [1.0, -0.7]), N),
                              0.4),
        "pd": ilc.PdIlc(ilc.PdOptions(kp=0.5, kd=0.2, shift=2), N),
    }
    axes = {a: job.axis(a) for a in job.axes}
    assert axes["no"]["algorithm"] == "norm_optimal" and axes["no"]["error_weight"] == 3
    assert axes["no"]["weight_filter"] == (2, 0.3) and axes["no"]["backend"] == "dense"
    assert axes["gr"]["step"] == "steepest" and axes["gr"]["q_filter"] == (2, 0.2)
    assert axes["inv"]["gain"] == 0.4 and axes["inv"]["den"] == [1.0, -0.7]
    assert (axes["pd"]["kp"], axes["pd"]["kd"], axes["pd"]["shift"]) == (0.5, 0.2, 2)
    assert "num" not in axes["pd"] and axes["pd"]["backend"] == "auto"
    rng = np.random.default_rng(11)
    for name, alg in by_hand.items():
        assert job.algorithm(name).name == alg.name
        learner = job.learner(name)
        a, s = learner.initial_state(), alg.initial_state()
        sent = np.zeros(N)  # the input of the first trial, u_0
        for _ in range(3):
            y = rng.standard_normal(N)
            up = learner.update(a, y)
            # The learner takes the input it sent as the applied one (clamped on the pd axis).
            alg.step(s, y, None if np.array_equal(sent, s.u) else sent)
            sent = np.clip(s.u, -0.3, 0.3) if name == "pd" else s.u.copy()
            np.testing.assert_array_equal(up.output, sent)
            assert a.learning == s
        if name == "pd":
            assert not np.array_equal(sent, s.u)  # the clamp was active


# ---- the GIL -----------------------------------------------------------------------------------

@pytest.mark.parametrize("which", ["norm_optimal", "model_free", "constrained"])
def test_family_steps_release_the_gil(which):
    from test_threads import largest_gap_fraction  # the detector of test_threads.py

    n = 400_000
    y = np.sin(np.arange(n) * 0.001)
    if which == "norm_optimal":
        alg = ilc.NormOptimalIlc(G19, ilc.NormOptimalOptions(weight_filter=ilc.butterworth(2, 0.2)), n)
        s = alg.initial_state()
        call = lambda: alg.step(s, y)  # noqa: E731
    elif which == "model_free":
        y = np.sin(np.arange(5 * n) * 0.001)  # the phases are cheap O(n): a longer trial
        mf = ilc.ModelFreeIlc(5 * n)
        s = mf.initial_state()

        def call():  # nominal and adjoint trials in turn, each a phase step of its own
            (mf.step_adjoint if ilc.ModelFreeIlc.phase(s) == "adjoint" else mf.step_nominal)(s, y)
    else:
        alg = ilc.ConstrainedNormOptimalIlc(G19, n, constraints=ilc.InputConstraints(u_min=-1e3, u_max=1e3))
        s = alg.initial_state()
        call = lambda: alg.step(s, y)  # noqa: E731
    assert largest_gap_fraction(call, 6) < 0.5


def test_axis_learner_drives_the_model_free_protocol():
    """AxisLearner (the tool's per-axis front end) with a ModelFreeIlc: the first update writes
    the adjoint input, the second u_{k+1}; limits that clip the adjoint input are refused with
    the library's message and leave the axis state as it was."""
    num, den = MODELS["paper19"]
    P = lifted(num, den, N)
    r = np.sin(np.linspace(0, np.pi, N))
    mf = ilc.ModelFreeIlc(N, ilc.ModelFreeOptions(alpha=0.2, step=1.0))
    learner = ilc.AxisLearner(mf, reference=r)
    a = learner.initial_state()
    y0 = P @ (a.output + r)  # the loop: y = P (u + r)
    up = learner.update(a, y0)
    z0 = y0 - r
    assert ilc.ModelFreeIlc.phase(a.learning) == "adjoint" and not up.report.adjoint_trial
    np.testing.assert_array_equal(up.output, -0.2 * z0[::-1])
    y1 = P @ (up.output + r)
    up = learner.update(a, y1)
    assert up.report.adjoint_trial and a.learning.iteration == 1
    close(up.output, gradient(P, np.zeros(N), -z0, 1.0), 1e-12)
    clipped = ilc.AxisLearner(mf, reference=r, limits=ilc.InputLimits(u_max=1e-3))
    b = clipped.initial_state()
    clipped.update(b, y0)  # the adjoint input is clipped when it is sent
    before = b.copy()
    with pytest.raises(ValueError, match=r"^model_free: the adjoint trial of trial 0 applied "):
        clipped.update(b, P @ (b.output + r))
    assert b == before
