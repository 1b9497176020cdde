"""A group of coupled axes from Python (issue 15): every binding against an independent numpy
computation written here. The lifted block G from the entries' impulse responses (numpy_reference),
the group Kalman-filter ILC's step from (5), (12), (13) and step 5(c) in dense matrices with
np.linalg.solve, a decoupled group against the SISO KalmanIlc binding per axis, GroupLearner's
limits and watchdog against numpy clipping and norms, MIMO ARX against np.linalg.lstsq on the
regression built here, the group's check maps from their formulas, and the state round trips."""

import copy
import pickle

import numpy as np
import pytest

import ilc
from family_reference import norm_optimal
from numpy_reference import butterworth, lifted, response

N = 14
BACKENDS = ["dense", "structured"]


def close(a, b, tol=1e-9):
    """|a - b|_inf <= tol max(1, |b|_inf), printing both sides on failure."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (a.shape, b.shape)
    scale = max(1.0, np.abs(b).max()) if b.size else 1.0
    err = np.abs(a - b).max() if b.size else 0.0
    assert err <= tol * scale, f"|a - b|_inf = {err:g} > {tol:g} * {scale:g}\na = {a}\nb = {b}"


def random_entry(rng, order, delay, gain=1.0):
    """A stable (num, den) of this order with `delay` leading zeros in num: poles of radius up to
    0.95 (a lightly damped complex pair from order 2)."""
    poles = []
    if order >= 2:
        r, th = rng.uniform(0.6, 0.95), rng.uniform(0.2, 2.5)
        poles += [r * np.exp(1j * th), r * np.exp(-1j * th)]
    while len(poles) < order:
        poles.append(rng.uniform(-0.9, 0.9))
    den = np.real(np.poly(poles))
    num = np.concatenate([np.zeros(delay), gain * rng.uniform(-1.0, 1.0, order)])
    num[delay] = gain * (0.5 + rng.uniform(0.0, 0.5))
    return list(num), list(den)


def random_group(seed, m=2, p=None, coupling=0.5):
    """Entries of a p x m coupled model (orders 1-3, delays 0-2); off-diagonal entries scaled."""
    rng = np.random.default_rng(seed)
    p = m if p is None else p
    return [[random_entry(rng, int(rng.integers(1, 4)), int(rng.integers(0, 3)),
                          1.0 if i == j else coupling) for j in range(m)] for i in range(p)]


def block_lifted(entries, n):
    """The (p n) x (m n) block matrix, block (i, j) the lower-triangular Toeplitz matrix of the
    impulse response of entry (i, j), built here."""
    return np.block([[lifted(num, den, n) for (num, den) in row] for row in entries])


def blockdiag(blocks):
    n = sum(b.shape[0] for b in blocks)
    out = np.zeros((n, n))
    k = 0
    for b in blocks:
        out[k:k + b.shape[0], k:k + b.shape[0]] = b
        k += b.shape[0]
    return out


def wu_inv(filters, m, n):
    """W_u^-1 = blockdiag(H_j H_j^T) with H_j the lifted (num, den) filters (I without any)."""
    if not filters:
        return np.eye(m * n)
    fs = filters if len(filters) == m else filters * m
    return blockdiag([lifted(b, a, n) @ lifted(b, a, n).T for (b, a) in fs])


# ---- the transfer matrix ---------------------------------------------------------------------------

@pytest.mark.parametrize("seed, m, p", [(1, 2, 2), (2, 3, 3), (3, 3, 2), (4, 1, 1)])
def test_lifted_filter_and_adjoint_are_the_block_matrix_of_the_impulse_responses(seed, m, p):
    entries = random_group(seed, m, p)
    G = ilc.TransferMatrix(entries)
    assert (G.outputs, G.inputs, G.square) == (p, m, p == m)
    ref = block_lifted(entries, N)
    close(G.lifted(N), ref, 1e-12)
    rng = np.random.default_rng(seed + 100)
    u, v = rng.standard_normal(m * N), rng.standard_normal(p * N)
    close(G.filter(u, N), ref @ u, 1e-12)
    close(G.filter_adjoint(v, N), ref.T @ v, 1e-12)
    # (n, channels) arrays give (n, channels) results: column j is channel j.
    close(G.filter(u.reshape(m, N).T), (ref @ u).reshape(p, N).T, 1e-12)
    close(G.filter_adjoint(v.reshape(p, N).T), (ref.T @ v).reshape(m, N).T, 1e-12)
    # The frequency response entry by entry, from the coefficients.
    w = np.array([0.0, 0.4, 1.3, np.pi])
    fr = G.frequency_response(w)
    assert fr.shape == (4, p, m)
    for i in range(p):
        for j in range(m):
            close(fr[:, i, j], response(*entries[i][j], w), 1e-12)
    close(G.frequency_response(0.4), fr[1], 0.0)


def test_entries_may_be_transfer_functions_or_pairs_and_diagonal_is_decoupled():
    g0, g1 = ilc.TransferFunction([0.0, 0.1], [1.0, -0.9]), ([0.0, 0.13], [1.0, -0.87])
    D = ilc.TransferMatrix.diagonal([g0, g1])
    assert D.decoupled and D.square and D.outputs == 2
    assert D.entry(1, 1).num == [0.0, 0.13] and D.entry(0, 1).num == [0.0]
    C = ilc.TransferMatrix([[g0, ([0.0, 0.05], [1.0, -0.5])], [([0.0], [1.0]), g1]])
    assert not C.decoupled
    assert [[e.den for e in row] for row in C.entries] == [[[1.0, -0.9], [1.0, -0.5]], [[1.0], [1.0, -0.87]]]
    with pytest.raises(IndexError, match="output 2 is out of range, expected 0 .. 1"):
        C.entry(2, 0)
    with pytest.raises(TypeError, match=r"transfer entry \[0\]\[1\] is a str"):
        ilc.TransferMatrix([[g0, "x"], [g0, g1]])
    with pytest.raises(ValueError, match="transfer row 1 has 1 entries, expected 2"):
        ilc.TransferMatrix([[g0, g1], [g0]])
    with pytest.raises(ValueError, match=r"u has shape \(14, 3\), expected \(n, 2\)"):
        C.filter(np.zeros((N, 3)))
    with pytest.raises(ValueError, match="n is None"):
        C.filter(np.zeros(2 * N))
    back = pickle.loads(pickle.dumps(C))
    close(back.lifted(6), C.lifted(6), 0.0)
    assert "TransferMatrix(2 x 2" in repr(C)


def test_from_state_space_has_the_markov_parameters_of_the_realisation():
    rng = np.random.default_rng(7)
    A = np.diag([0.9, -0.5, 0.3]) + 0.1 * rng.standard_normal((3, 3))
    B, C, D = rng.standard_normal((3, 2)), rng.standard_normal((2, 3)), rng.standard_normal((2, 2))
    G = ilc.TransferMatrix.from_state_space(A, B, C, D)
    # g(0) = D, g(t) = C A^(t-1) B, placed in the blocks of the lifted matrix by loops.
    g = [D] + [C @ np.linalg.matrix_power(A, t - 1) @ B for t in range(1, N)]
    ref = np.zeros((2 * N, 2 * N))
    for i in range(2):
        for j in range(2):
            for r in range(N):
                for c in range(r + 1):
                    ref[i * N + r, j * N + c] = g[r - c][i, j]
    close(G.lifted(N), ref, 1e-11)
    with pytest.raises(ValueError, match="B has 2 rows, expected 3"):
        ilc.TransferMatrix.from_state_space(A, B[:2], C, D)


@pytest.mark.parametrize("backend", BACKENDS)
def test_model_operator_and_gradient_ilc_on_a_group(backend):
    entries = random_group(11, 3)
    G, ref = ilc.TransferMatrix(entries), block_lifted(entries, N)
    op = ilc.make_model_operator(G, N, backend)
    assert op.samples == 3 * N and op.backend == backend
    rng = np.random.default_rng(12)
    x, z, u = (rng.standard_normal(3 * N) for _ in range(3))
    close(op.apply(x), ref @ x, 1e-12)
    close(op.apply_adjoint(x), ref.T @ x, 1e-12)
    beta = 0.3
    alg = ilc.GradientIlc(op, ilc.GradientOptions(beta=beta))
    s = ilc.LearningState(iteration=1, u=u)
    alg.step(s, z)
    close(s.u, u + beta * ref.T @ (-z), 1e-12)
    # A group Q filter: blockdiag(H H^T) channel by channel.
    b, a = butterworth(2, 0.3)
    Q = ilc.channelwise(ilc.zero_phase_filter(ilc.TransferFunction(b, a), N), 3)
    Hl = lifted(b, a, N)
    close(Q.matrix(), blockdiag([Hl @ Hl.T] * 3), 1e-12)
    alg_q = ilc.GradientIlc(op, ilc.GradientOptions(beta=beta), Q)
    s = ilc.LearningState(iteration=1, u=u)
    alg_q.step(s, z)
    close(s.u, blockdiag([Hl @ Hl.T] * 3) @ (u + beta * ref.T @ (-z)), 1e-12)
    with pytest.raises(ValueError, match=r"model is 3 x 2, expected a square transfer matrix"):
        ilc.make_model_operator(ilc.TransferMatrix(random_group(1, 2, 3)), N)


# ---- the group LQ design ----------------------------------------------------------------------

H_FILTERS = {"none": [], "one": [butterworth(2, 0.4)], "per_input": [butterworth(2, 0.4), butterworth(1, 0.6)]}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("filters", list(H_FILTERS))
def test_lq_operators_are_the_dense_block_formulas(backend, filters):
    m, zeta, dg = 2, 3.0, 0.4
    entries = random_group(21, m)
    G = ilc.TransferMatrix(entries)
    hs = H_FILTERS[filters]
    w = ilc.MimoLqWeights(zeta=zeta, H=hs, delta_g=dg)
    assert len(w.H) == len(hs)
    lq = ilc.make_mimo_lq(G, w, N, backend)
    assert (lq.backend, lq.channels, lq.trial_samples, lq.samples) == (backend, m, N, m * N)
    Gb = block_lifted(entries, N)
    M = wu_inv(hs, m, N) @ Gb.T * zeta
    S = np.eye(m * N) + Gb @ M
    rng = np.random.default_rng(22)
    x = rng.standard_normal(m * N)
    close(lq.apply_G(x), Gb @ x, 1e-11)
    close(lq.control(x), -M @ x, 1e-10)
    close(lq.solve_S(x), np.linalg.solve(S, x), 1e-9)
    e = (dg * Gb @ x).reshape(m, N)
    close(lq.model_error_energies(x), (e * e).sum(axis=1), 1e-10)
    assert lq.model_error_energy(x) == pytest.approx((e * e).sum(), rel=1e-10)
    assert isinstance(ilc.make_dense_mimo_lq(G, w, N), ilc.LqOperator)
    assert ilc.make_structured_mimo_lq(G, w, N).backend == "structured"


def test_weights_and_options_validate_with_the_library_messages():
    w = ilc.MimoLqWeights(zeta=1.0, H=[butterworth(2, 0.4)] * 2)
    with pytest.raises(ValueError, match="H has 2 filters, expected 0, 1 or 3"):
        w.validate(3)
    assert w.filter(1).num == pytest.approx(list(butterworth(2, 0.4)[0]))
    assert ilc.MimoLqWeights().filter(5) is None
    o = ilc.MimoKalmanOptions(r_n=[1e-4, 2e-4, 3e-4])
    assert o.r_n_of(2) == 3e-4 and o.gain == "per_output" and o.rule == "adaptive"
    with pytest.raises(ValueError, match="r_n has 3 values, expected 1 or 2"):
        o.validate(2)
    with pytest.raises(ValueError, match=r"r_n\[1\] -1 must be a finite variance > 0"):
        ilc.MimoKalmanOptions(r_n=[1e-4, -1.0]).validate(2)
    with pytest.raises(ValueError, match="gain 'diag' is not known, expected scalar or per_output"):
        ilc.MimoKalmanOptions(gain="diag")
    G = ilc.TransferMatrix(random_group(1, 2, 3))
    with pytest.raises(ValueError, match="expected a square transfer matrix"):
        ilc.make_mimo_lq(G, ilc.MimoLqWeights(), N)


# ---- the group Kalman-filter ILC: one step against (5), (12), (13) --------------------------------

def dense_mimo_step(Gb, M, S, m, n, st, z, applied, rule, gain, r_n, r_dd, dg, kappa_fixed):
    """One step of Algorithm 1 on a group, written from (5), (12), (13) and step 5(c)."""
    u, zh = st["u"], st["z_hat"]
    ua = u if applied is None else applied
    if gain == "per_output":
        p = st["p_outputs"]
        kap = np.full(m, kappa_fixed) if rule == "fixed" else p / (p + r_n)
    else:
        p = np.array([st["p"]])
        kap = np.array([kappa_fixed if rule == "fixed" else p[0] / (p[0] + r_n[0])])
    K = np.repeat(kap, n) if gain == "per_output" else np.full(m * n, kap[0])
    z_next = zh + np.linalg.solve(S, K * (z - zh) - Gb @ (ua - u))       # (5), (13)
    u_next = -M @ z_next                                                  # (12)
    out = {"u": u_next, "z_hat": z_next, "kappa": kap, "p_used": p, "r_delta": None, "p_next": p}
    if rule != "fixed":
        d = (dg * Gb @ (u_next - ua)).reshape(m, n)
        if gain == "per_output":
            r_delta = r_dd + ((d * d).sum(axis=1) / (n - 1) if rule == "adaptive" else np.zeros(m))
        else:
            r_delta = np.array([r_dd + ((d * d).sum() / (m * (n - 1)) if rule == "adaptive" else 0.0)])
        rn = r_n if gain == "per_output" else r_n[:1]
        out["r_delta"] = r_delta
        out["p_next"] = p * rn / (p + rn) + r_delta
    return out


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("gain", ["per_output", "scalar"])
@pytest.mark.parametrize("rule", ["adaptive", "kalman", "fixed"])
@pytest.mark.parametrize("use_applied", [False, True])
def test_mimo_kalman_step_is_5_12_13_in_dense_matrices(backend, gain, rule, use_applied):
    m, zeta, dg, r_dd = 3, 50.0, 0.5, 1e-6
    r_n = np.array([5e-5, 1e-4, 2e-4]) if gain == "per_output" else np.array([5e-5])
    entries = random_group(31, m)
    G = ilc.TransferMatrix(entries)
    hs = [butterworth(2, 0.4)]
    lq = ilc.make_mimo_lq(G, ilc.MimoLqWeights(zeta=zeta, H=hs, delta_g=dg), N, backend)
    opts = ilc.MimoKalmanOptions(rule=rule, gain=gain, p0=0.02, r_n=list(r_n), r_delta_d=r_dd, kappa=0.8)
    alg = ilc.MimoKalmanIlc(lq, opts)
    assert alg.channels == m and alg.samples == m * N and alg.options.gain == gain
    s0 = alg.initial_state()
    if gain == "per_output":
        close(s0.p_outputs, np.full(m, 0.02), 0.0)
    else:
        assert s0.p == 0.02 and s0.p_outputs.size == 0
    Gb = block_lifted(entries, N)
    M = wu_inv(hs, m, N) @ Gb.T * zeta
    S = np.eye(m * N) + Gb @ M
    rng = np.random.default_rng(32)
    st = {"u": 0.1 * rng.standard_normal(m * N), "z_hat": 0.1 * rng.standard_normal(m * N),
          "p_outputs": np.array([1e-3, 4e-4, 2e-5]), "p": 3e-4}
    state = ilc.LearningState(iteration=4, u=st["u"], z_hat=st["z_hat"],
                              p=0.0 if gain == "per_output" else st["p"],
                              p_outputs=st["p_outputs"] if gain == "per_output" else None)
    alg.validate(state)
    z = 0.2 * rng.standard_normal(m * N)
    applied = st["u"] + 0.05 * rng.standard_normal(m * N) if use_applied else None
    for trial in range(2):  # the step from the given state, then the step from the first's result
        ref = dense_mimo_step(Gb, M, S, m, N, st, z, applied if trial == 0 else None, rule, gain,
                              r_n, r_dd, dg, 0.8)
        rep = alg.step(state, z, applied if trial == 0 else None)
        close(state.u, ref["u"], 1e-9)
        close(state.z_hat, ref["z_hat"], 1e-9)
        assert state.iteration == 5 + trial and rep.iteration == 4 + trial
        assert rep.kappa == pytest.approx(ref["kappa"].mean(), rel=1e-12)
        assert rep.norm_2 == pytest.approx(np.linalg.norm(z), rel=1e-14)
        assert rep.norm_inf == np.abs(z).max()
        if gain == "per_output":
            close(rep.kappa_outputs, ref["kappa"], 1e-12)
            close(state.p_outputs, ref["p_next"], 1e-9)
            assert state.p == 0.0
        else:
            assert rep.kappa_outputs is None and rep.p_outputs is None
            assert state.p == pytest.approx(ref["p_next"][0], rel=1e-9)
        if rule == "fixed":
            assert rep.p is None and rep.r_delta is None and rep.r_delta_outputs is None
        else:
            assert rep.p == pytest.approx(ref["p_used"].mean(), rel=1e-12)
            assert rep.r_delta == pytest.approx(ref["r_delta"].mean(), rel=1e-9)
            if gain == "per_output":
                close(rep.p_outputs, ref["p_used"], 1e-12)
                close(rep.r_delta_outputs, ref["r_delta"], 1e-9)
        st = {"u": ref["u"], "z_hat": ref["z_hat"],
              "p_outputs": ref["p_next"] if gain == "per_output" else None,
              "p": ref["p_next"][0] if gain == "scalar" else 0.0}
        z = 0.5 * z + 0.01 * rng.standard_normal(m * N)


def test_mimo_kalman_step_errors_leave_the_state_unchanged():
    lq = ilc.make_mimo_lq(ilc.TransferMatrix(random_group(41, 2)), ilc.MimoLqWeights(), N)
    alg = ilc.MimoKalmanIlc(lq)
    s = alg.initial_state()
    before = s.copy()
    with pytest.raises(ValueError, match=f"has {N} samples, expected {2 * N}"):
        alg.step(s, np.zeros(N))
    bad = np.zeros(2 * N)
    bad[3] = np.nan
    with pytest.raises(ValueError, match="nan"):
        alg.step(s, bad)
    assert s == before
    with pytest.raises(ValueError, match="p_outputs"):
        alg.validate(ilc.LearningState(u=np.zeros(2 * N), z_hat=np.zeros(2 * N), p_outputs=[1.0]))


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_decoupled_group_is_the_siso_kalman_ilc_on_each_axis(backend):
    # Two axes without coupling, each with its own model, input filter and r_n: the group with a
    # per-output gain equals two SISO KalmanIlc bindings over ten noisy trials, to 1e-12.
    models = [([0.0, 0.1], [1.0, -0.9]), ([0.0, 0.0, 0.05, 0.03], [1.0, -1.7, 0.9])]
    filters = [butterworth(2, 0.2), butterworth(1, 0.5)]
    r_n = [5e-5, 2e-4]
    zeta, dg, n = 1e3, 0.5, 30
    G = ilc.TransferMatrix.diagonal([ilc.TransferFunction(*g) for g in models])
    hs = [ilc.TransferFunction(*h) for h in filters]
    group = ilc.MimoKalmanIlc(ilc.make_mimo_lq(G, ilc.MimoLqWeights(zeta=zeta, H=hs, delta_g=dg), n, backend),
                              ilc.MimoKalmanOptions(rule="adaptive", gain="per_output", p0=1e4, r_n=r_n))
    siso = [ilc.KalmanIlc(ilc.make_lq(ilc.TransferFunction(*g), ilc.LqWeights(zeta=zeta, H=h, delta_g=dg), n, backend),
                          ilc.KalmanOptions(rule="adaptive", p0=1e4, r_n=rn))
            for g, h, rn in zip(models, hs, r_n)]
    gs, ss = group.initial_state(), [a.initial_state() for a in siso]
    rng = np.random.default_rng(51)
    truth = [ilc.TransferFunction(*g) for g in models]
    r = np.sin(np.linspace(0, 3, n))
    for k in range(10):
        z = [truth[j].filter(np.asarray(ss[j].u) + r) - r + rng.normal(0, np.sqrt(r_n[j]), n)
             for j in range(2)]
        rep = group.step(gs, np.concatenate(z))
        reps = [siso[j].step(ss[j], z[j]) for j in range(2)]
        for j in range(2):
            close(gs.u[j * n:(j + 1) * n], ss[j].u, 1e-12)
            close(gs.z_hat[j * n:(j + 1) * n], ss[j].z_hat, 1e-12)
            assert gs.p_outputs[j] == pytest.approx(ss[j].p, rel=1e-12)
            assert rep.kappa_outputs[j] == pytest.approx(reps[j].kappa, rel=1e-12)
            assert rep.r_delta_outputs[j] == pytest.approx(reps[j].r_delta, rel=1e-12)
    assert gs.iteration == 10


@pytest.mark.parametrize("backend", BACKENDS)
def test_group_norm_optimal_is_the_closed_form_on_the_block_model(backend):
    entries = random_group(61, 2)
    Gb = block_lifted(entries, N)
    opts = ilc.NormOptimalOptions(error_weight=2.0, input_weight=0.3, change_weight=0.5)
    alg = ilc.make_norm_optimal(ilc.TransferMatrix(entries), opts, N, backend)
    assert alg.name == "norm_optimal" and alg.samples == 2 * N and alg.backend == backend
    w = ilc.norm_optimal_weights(opts)
    assert w.zeta == pytest.approx(2.0 / 0.8) and w.H == []
    rng = np.random.default_rng(62)
    u, z = rng.standard_normal(2 * N), rng.standard_normal(2 * N)
    s = ilc.LearningState(iteration=2, u=u)
    alg.step(s, z)
    close(s.u, norm_optimal(Gb, u, -z, 2.0, 0.3, 0.5), 1e-9)


# ---- GroupLearner ---------------------------------------------------------------------------------

def coupled_learner(**kw):
    entries = random_group(71, 2)
    lq = ilc.make_mimo_lq(ilc.TransferMatrix(entries), ilc.MimoLqWeights(zeta=100.0, delta_g=0.3), N)
    alg = ilc.MimoKalmanIlc(lq, ilc.MimoKalmanOptions(p0=1.0, r_n=[1e-3, 2e-3]))
    return alg, ilc.GroupLearner(alg, 2, **kw)


def test_group_learner_clips_each_axis_by_its_limit_and_passes_the_applied_input_on():
    rng = np.random.default_rng(72)
    r = rng.standard_normal(2 * N)
    u_max = 0.05
    alg, learner = coupled_learner(reference=r, limits=[ilc.InputLimits(u_max=u_max), ilc.InputLimits()])
    assert (learner.axes, learner.trial_samples, learner.samples) == (2, N, 2 * N)
    close(learner.reference, r, 0.0)
    s = learner.initial_state()
    mirror = alg.initial_state()  # the algorithm stepped by hand, with numpy's clipping
    sent = np.zeros(2 * N)
    mirror_prev = np.zeros(2 * N)
    for k in range(3):
        y = r + rng.standard_normal(2 * N)
        up = learner.update(s, y)
        alg.step(mirror, y - r, sent if k else None)
        assert up.committed and up.applied_differs == bool(np.any(sent != mirror_prev))
        assert s.learning == mirror
        want = np.asarray(mirror.u).copy()
        want[:N] = np.clip(want[:N], -u_max, u_max)
        close(up.output, want, 0.0)
        close(s.output, want, 0.0)
        assert up.clip[0].u_clipped == int(np.sum(np.abs(mirror.u[:N]) > u_max))
        assert up.clip[1].u_clipped == 0 and not up.clip[1].clipped
        assert up.clip[0].u_clipped > 0
        for j in range(2):
            zj = (y - r)[j * N:(j + 1) * N]
            assert up.axes[j].norm_2 == pytest.approx(np.linalg.norm(zj), rel=1e-14)
            assert up.axes[j].kappa == up.report.kappa_outputs[j]
            assert up.axes[j].kappa_outputs is None
        assert up.report.norm_2 == pytest.approx(np.linalg.norm(y - r), rel=1e-14)
        mirror_prev = np.asarray(mirror.u).copy()
        sent = want


def test_group_learner_takes_n_by_m_arrays_and_refuses_when_one_axis_diverges():
    _, learner = coupled_learner(watchdog=[ilc.WatchdogOptions(after=1, policy="refuse"), ilc.WatchdogOptions()])
    s1, s2 = learner.initial_state(), learner.initial_state()
    y = np.random.default_rng(73).standard_normal(2 * N)
    learner.update(s1, y)
    learner.update(s2, y.reshape(2, N).T)  # the (n, m) form of the same signal
    assert s1 == s2
    before = s1.copy()
    grown = y.copy()
    grown[:N] *= 3.0  # axis 0 grows, axis 1 does not
    up = learner.update(s1, grown)
    assert not up.committed and up.watchdog[0].refuse and not up.watchdog[1].growth
    assert s1 == before
    with pytest.raises(ValueError, match=r"measured signal has shape \(14, 3\), expected \(14, 2\)"):
        learner.update(s1, np.zeros((N, 3)))
    with pytest.raises(ValueError, match="limits has 3 entries, expected 0 or 2"):
        ilc.GroupLearner(learner.algorithm, 2, limits=[ilc.InputLimits()] * 3)


def test_split_join_and_state_round_trips():
    _, learner = coupled_learner()
    s = learner.initial_state()
    rng = np.random.default_rng(74)
    for _ in range(2):
        learner.update(s, rng.standard_normal(2 * N))
    axes = learner.split(s)
    assert len(axes) == 2 and all(isinstance(a, ilc.AxisState) for a in axes)
    for j, a in enumerate(axes):
        assert a.learning.iteration == 2
        close(a.learning.u, s.learning.u[j * N:(j + 1) * N], 0.0)
        close(a.output, s.output[j * N:(j + 1) * N], 0.0)
        assert a.learning.p == s.learning.p_outputs[j] and a.learning.p_outputs.size == 0
        assert a.watchdog == s.watchdog[j]
    assert learner.join(axes) == s
    learner.validate(s)
    # Pickle and copy: exact, and independent.
    back = pickle.loads(pickle.dumps(s))
    assert back == s and copy.deepcopy(s) == s and copy.copy(s) == s
    c = s.copy()
    learner.update(c, rng.standard_normal(2 * N))
    assert c != s and back == s
    assert pickle.loads(pickle.dumps(axes[1])) == axes[1]
    made = ilc.GroupState(learning=s.learning, output=s.output, watchdog=s.watchdog)
    assert made == s
    st = s.learning
    assert pickle.loads(pickle.dumps(st)) == st
    close(pickle.loads(pickle.dumps(st)).p_outputs, st.p_outputs, 0.0)
    # One scalar gain: the axes' p must agree. Two states of the same iteration learned from
    # different data have different p; their axes do not join.
    scalar = ilc.MimoKalmanIlc(ilc.make_mimo_lq(ilc.TransferMatrix(random_group(71, 2)),
                                                ilc.MimoLqWeights(delta_g=0.3), N),
                               ilc.MimoKalmanOptions(gain="scalar", p0=1.0, r_n=1e-3))
    gl = ilc.GroupLearner(scalar, 2)
    sa, sb = gl.initial_state(), gl.initial_state()
    gl.update(sa, rng.standard_normal(2 * N))
    gl.update(sb, 3.0 * rng.standard_normal(2 * N))
    assert sa.learning.p != sb.learning.p and sa.learning.p_outputs.size == 0
    assert gl.join(gl.split(sa)) == sa
    with pytest.raises(ValueError, match="differs from axis 0 p"):
        gl.join([gl.split(sa)[0], gl.split(sb)[1]])


def test_the_report_carries_and_pickles_the_per_output_fields():
    r = ilc.TrialReport(iteration=3, kappa=0.5, kappa_outputs=[0.4, 0.6], p_outputs=[1.0, 2.0],
                        r_delta_outputs=[1e-6, 3e-6])
    close(r.kappa_outputs, [0.4, 0.6], 0.0)
    back = pickle.loads(pickle.dumps(r))
    assert back == r and back.r_delta_outputs[1] == 3e-6
    assert r != ilc.TrialReport(iteration=3, kappa=0.5, kappa_outputs=[0.4, 0.6])
    assert "kappa_outputs=[0.4, 0.6]" in repr(r)
    assert pickle.loads(pickle.dumps(ilc.TrialReport(iteration=1))).kappa_outputs is None
    # A report pickled before the group fields (ten fields) restores with them empty.
    old = ilc.TrialReport.__new__(ilc.TrialReport)
    old.__setstate__((1, 0.9, None, None, 0.5, 0.25, None, None, None, False))
    assert old == ilc.TrialReport(iteration=1, kappa=0.9, norm_inf=0.5, norm_2=0.25)
    assert old.kappa_outputs is None and old.p_outputs is None and old.r_delta_outputs is None


# ---- MIMO ARX and the group excitation ---------------------------------------------------------

def mimo_arx_regression(u, y, i, na, nb, nk):
    """The regression of output i, written from identify_mimo_arx's documented phi_i(t)."""
    m = u.shape[1]
    start = max([na] + [nk[j] + nb[j] - 1 for j in range(m)])
    rows = []
    for t in range(start, len(y)):
        row = [-y[t - l, i] for l in range(1, na + 1)]
        for j in range(m):
            row += [u[t - nk[j] - l, j] for l in range(nb[j])]
        rows.append(row)
    return np.array(rows), y[start:, i]


def test_identify_mimo_arx_is_the_least_squares_solution_of_each_outputs_regression():
    opts = ilc.ExcitationOptions(samples=400, amplitude=1.0, kind="prbs", band=0.5, seed=3)
    u = ilc.excitation_group(opts, 2)
    assert u.shape == (400, 2) and np.abs(u).max() <= 1.0
    truth = ilc.TransferMatrix([[([0.0, 0.5, 0.2], [1.0, -0.8]), ([0.0, 0.0, 0.3], [1.0, -0.8])],
                                [([0.0, 0.1], [1.0, -0.5, 0.3]), ([0.0, 0.4, -0.1], [1.0, -0.5, 0.3])]])
    rng = np.random.default_rng(81)
    y = truth.filter(u) + 0.01 * rng.standard_normal((400, 2))
    na, nb, nk = [1, 2], [[2, 2], [2, 2]], [[1, 1], [1, 1]]
    res = ilc.identify_mimo_arx(u, y, ilc.MimoArxOrders(na=na, nb=nb, nk=nk))
    for i in range(2):
        phi, rhs = mimo_arx_regression(u, y, i, na[i], nb[i], nk[i])
        theta = np.linalg.lstsq(phi, rhs, rcond=None)[0]
        close(res.theta[i], theta, 1e-9)
        assert res.equations[i] == len(rhs)
        e = rhs - phi @ theta
        assert res.residual_variance[i] == pytest.approx(e @ e / (len(rhs) - len(theta)), rel=1e-8)
        # G_ij = B_ij / A_i with the delay's leading zeros.
        a = theta[:na[i]]
        for j in range(2):
            g = res.model.entry(i, j)
            b = theta[na[i] + 2 * j: na[i] + 2 * j + 2]
            close(g.den, np.concatenate([[1.0], a]), 1e-12)
            close(g.num, np.concatenate([[0.0], b]), 1e-12)
    assert res.fit_percent.shape == (2,) and res.residual_covariance.shape == (2, 2)
    # A 1 x 1 group is identify_arx.
    one = ilc.identify_mimo_arx(u[:, 0], y[:, 0], ilc.MimoArxOrders.uniform(ilc.ArxOrders(na=1, nb=2, nk=1)))
    close(one.theta[0], ilc.identify_arx(u[:, 0], y[:, 0], ilc.ArxOrders(na=1, nb=2, nk=1)).theta, 0.0)
    with pytest.raises(ValueError, match=r"ARX na has 3 entries, expected 1 or 2"):
        ilc.identify_mimo_arx(u, y, ilc.MimoArxOrders(na=[1, 1, 1]))
    bad = u.copy()
    bad[7, 1] = np.nan
    with pytest.raises(ValueError, match="input 1 sample 7 is nan"):
        ilc.identify_mimo_arx(bad, y)


def test_excitation_group_channels_are_uncorrelated():
    n = 256
    u = ilc.excitation_group(ilc.ExcitationOptions(samples=n, amplitude=2.0, kind="multisine", band=0.5, seed=4), 3)
    assert u.shape == (n, 3) and np.abs(u).max() <= 2.0 + 1e-12
    f = np.fft.rfft(u, axis=0)
    for a in range(3):
        for b in range(a + 1, 3):
            # Circular cross-correlation at every lag, by the DFT: zero for disjoint spectra.
            r = np.fft.irfft(np.conj(f[:, a]) * f[:, b], n)
            assert np.abs(r).max() < 1e-9 * n
    prbs = ilc.ExcitationOptions(samples=500, kind="prbs", band=1.0, seed=1)
    assert ilc.excitation_group_period(prbs, 2) == 255
    with pytest.raises(ValueError):
        ilc.excitation_group(prbs, 0)


# ---- the group's trial-to-trial map ------------------------------------------------------------

def test_the_three_group_maps_are_their_formulas():
    m, n = 2, 10
    G_e, P_e = random_group(91, m), random_group(92, m)
    G, P = ilc.TransferMatrix(G_e), ilc.TransferMatrix(P_e)
    Gb, Pb = block_lifted(G_e, n), block_lifted(P_e, n)
    I = np.eye(m * n)
    hs = [butterworth(2, 0.4)]
    zeta = 5.0
    M = wu_inv(hs, m, n) @ Gb.T * zeta
    S = I + Gb @ M
    km = ilc.MimoKalmanMap(G, weights=ilc.MimoLqWeights(zeta=zeta, H=hs), kappa_min=0.3, kappa_max=0.9,
                           per_output=True)
    kap = np.array([0.3, 0.9])
    T = I - np.linalg.solve(S, np.diag(np.repeat(kap, n)) @ (I + Pb @ M))
    close(ilc.lifted_mimo_trial_map(km, P, n, kap), T, 1e-9)
    close(ilc.lifted_mimo_trial_map(km, P, n, 0.5), I - 0.5 * np.linalg.solve(S, I + Pb @ M), 1e-9)
    # Norm-optimal: T = (1 - r) I - M S^-1 (P - r G), r = rho / c, zeta = W / c.
    W, rho, lam = 2.0, 0.2, 0.6
    c, rr = rho + lam, rho / (rho + lam)
    Mn = Gb.T * (W / c)
    Sn = I + Gb @ Mn
    nm = ilc.MimoNormOptimalMap(G, error_weight=W, input_weight=rho, change_weight=lam)
    close(ilc.lifted_mimo_trial_map(nm, P, n), (1 - rr) * I - Mn @ np.linalg.solve(Sn, Pb - rr * Gb), 1e-9)
    # Gradient: T = Q (I - beta G^T P), E = I - beta P G^T.
    beta = 0.4
    gm = ilc.MimoGradientMap(G, beta=beta)
    Tg = I - beta * Gb.T @ Pb
    close(ilc.lifted_mimo_trial_map(gm, P, n), Tg, 1e-12)
    # The lifted analysis: rho and norm of the block map over the corners of the gains.
    rep = ilc.analyse_mimo_trial_map(km, P, n, "lifted")
    assert isinstance(rep, ilc.MimoMapReport) and rep.method == "lifted"
    assert repr(rep).startswith("MimoMapReport(method='lifted', map='input', rho=")
    corners = [np.array([a, b]) for a in (0.3, 0.9) for b in (0.3, 0.9)]
    Ts = [I - np.linalg.solve(S, np.diag(np.repeat(k, n)) @ (I + Pb @ M)) for k in corners]
    # (Eigenvalues of a non-normal map are sensitive: rho to 1e-7, the norm to 1e-9.)
    assert rep.rho == pytest.approx(max(np.abs(np.linalg.eigvals(t)).max() for t in Ts), rel=1e-7)
    assert rep.norm == pytest.approx(max(np.linalg.norm(t, 2) for t in Ts), rel=1e-9)
    assert rep.kappa_norm_per_output.shape == (2,)
    rg = ilc.analyse_mimo_lifted(ilc.MimoGradientMap(G, beta=beta), P, n)
    assert rg.input_rho == pytest.approx(np.abs(np.linalg.eigvals(Tg)).max(), rel=1e-7)
    assert rg.input_norm == pytest.approx(np.linalg.norm(Tg, 2), rel=1e-9)
    # Frequency: T(e^{iw}) = D_Q (I - beta G(w)^H P(w)) from the entries' responses.
    w = 0.7
    Gw = np.array([[response(*e, w) for e in row] for row in G_e])
    Pw = np.array([[response(*e, w) for e in row] for row in P_e])
    close(ilc.mimo_trial_map_response(gm, P, w), np.eye(m) - beta * Gw.conj().T @ Pw, 1e-12)
    rf = ilc.analyse_mimo_frequency(gm, P, 256)
    assert rf.method == "frequency" and rf.input_norm >= np.linalg.norm(np.eye(m) - beta * Gw.conj().T @ Pw, 2) - 1e-12
    with pytest.raises(TypeError, match="expected a MimoKalmanMap, MimoNormOptimalMap or MimoGradientMap"):
        ilc.analyse_mimo_trial_map(ilc.GradientMap(ilc.TransferFunction([0.0, 1.0], [1.0])), P, n)
    with pytest.raises(ValueError, match=r"plant P is 3 x 3, expected 2 x 2"):
        ilc.lifted_mimo_trial_map(gm, ilc.TransferMatrix(random_group(93, 3)), n)


@pytest.mark.parametrize("name, cites", [
    ("MimoKalmanIlc", ["(5)", "(12)", "(13)", "step 5(c)"]),
    ("MimoLqWeights", ["(7)"]),
    ("MimoLqOperator", ["(12)", "(13)"]),
    ("MimoKalmanMap", ["(12)", "(13)"]),
    ("make_norm_optimal", ["(12)", "(13)"]),
])
def test_the_group_docstrings_cite_the_paper(name, cites):
    doc = getattr(ilc, name).__doc__
    for c in cites:
        assert c in doc, (name, c)


def test_group_update_releases_the_gil_and_refuses_a_state_in_use():
    # As test_threads.py for one axis: the main thread keeps running during an update in another
    # thread, and reading the state meanwhile raises instead of racing.
    import threading

    from test_threads import largest_gap_fraction
    n = 100_000
    g = ilc.paper.motor_model(1)
    c = ilc.TransferFunction([0.5 * b for b in g.num], g.den)
    G = ilc.TransferMatrix([[g, c], [c, g]])
    w = ilc.paper.lq_weights()
    alg = ilc.MimoKalmanIlc(ilc.make_mimo_lq(G, ilc.MimoLqWeights(zeta=w.zeta, H=[w.H], delta_g=w.delta_g), n))
    learner = ilc.GroupLearner(alg, 2)
    s = learner.initial_state()
    y = np.sin(np.arange(2 * n) * 0.001)
    assert largest_gap_fraction(lambda: learner.update(s, y), 4) < 0.5
    done = threading.Event()
    t = threading.Thread(target=lambda: ([learner.update(s, y) for _ in range(6)], done.set()))
    refused = 0
    t.start()
    while not done.is_set():
        try:
            s.output
        except RuntimeError as e:
            assert str(e) == "the group state is being updated in another thread; use one state per thread"
            refused += 1
    t.join()
    assert refused > 0 and s.learning.iteration == 10
