"""LearningState from Python: numpy views without copies, snapshots across steps, ==, pickling,
copies, and the report's None values."""

import copy
import pickle

import numpy as np
import pytest

import ilc

N = 64


def algorithms():
    G = ilc.TransferFunction([0.0, 0.1], [1.0, -0.9])
    lq = ilc.make_lq(G, ilc.paper.lq_weights(), N)
    m = 8
    dense = ilc.make_lq(G, ilc.paper.lq_weights(), m, backend="dense")
    return {
        "adaptive": ilc.KalmanIlc(lq, ilc.paper.kalman_options("adaptive")),
        "fixed": ilc.KalmanIlc(lq, ilc.paper.kalman_options("fixed")),
        "traditional": ilc.paper.traditional_ilc(N),
        "full_covariance": ilc.FullCovarianceIlc(dense, 1e4 * np.eye(m), 5e-5 * np.eye(m), 1e-6 * np.eye(m)),
    }


ALGS = algorithms()


@pytest.fixture(params=sorted(ALGS))
def alg(request):
    return ALGS[request.param]


def y_of(n, k):
    return np.cos(np.arange(n) * (0.1 + 0.01 * k))


def test_u_and_z_hat_are_float64_views_of_the_state(alg):
    s = alg.initial_state()
    alg.step(s, y_of(alg.samples, 0))
    u = s.u
    assert u.dtype == np.float64 and u.shape == (alg.samples,)
    assert not u.flags.writeable and not u.flags.owndata
    # two reads see the same memory: no copy per access
    assert np.shares_memory(s.u, u)
    if alg.name != "traditional":
        assert np.shares_memory(s.z_hat, s.z_hat)
    with pytest.raises(ValueError):
        u[0] = 1.0


def test_a_view_held_across_steps_keeps_u_k(alg):
    s = alg.initial_state()
    views, values = [], []
    for k in range(4):
        views.append(s.u)
        values.append(np.array(s.u))
        alg.step(s, y_of(alg.samples, k))
    for v, w in zip(views, values):
        assert np.array_equal(v, w)  # each view still shows the u_k it was taken of
    assert not np.array_equal(views[-1], s.u)
    del s  # views keep their memory after the state is gone
    assert np.array_equal(views[2], values[2])


def test_steps_with_and_without_views_agree_bit_for_bit(alg):
    a, b = alg.initial_state(), alg.initial_state()
    held = []
    for k in range(5):
        held.append((a.u, a.z_hat))
        ra = alg.step(a, y_of(alg.samples, k))
        rb = alg.step(b, y_of(alg.samples, k))
        assert ra == rb
    assert a == b


def test_equality_pickling_and_copies(alg):
    s = alg.initial_state()
    for k in range(3):
        alg.step(s, y_of(alg.samples, k))
    t = pickle.loads(pickle.dumps(s))
    assert t == s and t is not s
    assert t.iteration == 3 and np.array_equal(t.u, s.u) and np.array_equal(t.P, s.P)
    c = copy.deepcopy(s)
    assert c == s and not np.shares_memory(c.u, s.u)
    # the restored state continues exactly like the original
    r1 = alg.step(s, y_of(alg.samples, 3))
    r2 = alg.step(t, y_of(alg.samples, 3))
    assert r1 == r2 and s == t
    assert s != c
    # a one-ulp change is a different state
    d = c.copy()
    u = np.array(d.u)
    u[0] = np.nextafter(u[0], np.inf)
    d.u = u
    assert d != c
    assert pickle.loads(pickle.dumps(r1)) == r1


def test_assignment_copies_in_and_is_validated_by_step():
    alg = ALGS["adaptive"]
    s = alg.initial_state()
    u = np.linspace(0, 1, N)
    s.u = u
    u[0] = 99.0
    assert s.u[0] == 0.0
    s.u = np.zeros(N - 1)
    with pytest.raises(ValueError, match="learning state u has 63 samples, expected 64"):
        alg.step(s, y_of(N, 0))
    s2 = ilc.LearningState(iteration=2, u=np.zeros(N), z_hat=np.zeros(N), p=1.0)
    alg.validate(s2)
    assert alg.step(s2, y_of(N, 0)).iteration == 2


def test_report_has_none_where_the_cpp_has_no_value():
    s = ALGS["traditional"].initial_state()
    r = ALGS["traditional"].step(s, y_of(N, 0))
    assert (r.kappa, r.p, r.r_delta) == (None, None, None)
    s = ALGS["fixed"].initial_state()
    r = ALGS["fixed"].step(s, y_of(N, 0))
    assert r.kappa == 0.99 and r.p is None and r.r_delta is None
    assert "kappa=0.99" in repr(r)


def test_other_dtypes_are_converted():
    alg = ALGS["adaptive"]
    a, b = alg.initial_state(), alg.initial_state()
    y = (np.arange(N) % 5).astype(np.int32)
    assert alg.step(a, y) == alg.step(b, y.astype(float))
    assert a == b
    assert alg.step(a, list(map(float, y))) == alg.step(b, y.astype(np.float32))


def test_pickles_through_the_librarys_flatten():
    # The pickle holds the library's named fields (state_io.hpp), so a member added to the C++
    # state cannot be dropped by the binding.
    s = ALGS["full_covariance"].initial_state()
    ALGS["full_covariance"].step(s, y_of(8, 0))
    state = s.__getstate__()
    assert state[0] == 2
    assert [f[0] for f in state[1]] == [
        "iteration", "u", "z_hat", "p", "P", "nominal_u", "nominal_z", "p_outputs"]
    # Without "u" (a field every state has) the restore is refused; "p_outputs" may be missing
    # (a state pickled before groups existed).
    with pytest.raises(ValueError, match="field"):
        ilc.LearningState.__new__(ilc.LearningState).__setstate__((2, state[1][:1] + state[1][2:]))
    old = ilc.LearningState.__new__(ilc.LearningState)
    old.__setstate__((2, state[1][:-1]))
    assert old == s
