"""InputLimits, DivergenceWatchdog and AxisLearner from Python, against independent numpy
statements of what they promise (the bounds as a controller checks them, the growth count, the
composition z = y - r -> step -> limits), and their errors, equality and pickling."""

import pickle

import numpy as np
import pytest

import ilc

N = 50
G = ilc.TransferFunction([0.0, 0.1], [1.0, -0.9])


def kalman():
    return ilc.KalmanIlc(ilc.make_lq(G, ilc.paper.lq_weights(), N), ilc.paper.kalman_options())


@pytest.mark.parametrize("seed", range(5))
def test_limits_hold_exactly_as_a_controller_checks_them(seed):
    rng = np.random.default_rng(seed)
    applied = rng.normal(scale=0.3, size=N)
    u = rng.normal(scale=0.6, size=N)
    limits = ilc.InputLimits(u_max=0.5, du_max=0.2)
    out, report = limits.apply(applied, u)
    assert np.all(np.abs(out - applied) <= 0.2) or report.du_violated > 0
    assert np.all(np.abs(out) <= 0.5)
    moved = out != u
    assert report.du_clipped + report.u_clipped >= np.count_nonzero(moved) > 0
    assert report.clipped and report.first_clipped == int(np.argmax(moved))
    assert report.largest_u == np.max(np.abs(u))
    assert report.largest_change == np.max(np.abs(u - applied))
    # samples within both bounds are untouched
    inside = (np.abs(u) <= 0.5) & (np.abs(u - applied) <= 0.2)
    assert np.array_equal(out[inside], u[inside])
    # u itself is not changed
    assert not np.array_equal(out, u)


def test_limits_errors():
    with pytest.raises(ValueError, match=r"^u_max -1 must be a finite number > 0$"):
        ilc.InputLimits(u_max=-1.0).validate()
    with pytest.raises(ValueError, match=r"^applied input has 3 samples, expected 4$"):
        ilc.InputLimits(u_max=1.0).apply(np.zeros(3), np.zeros(4))
    assert not ilc.InputLimits().any


def test_watchdog_counts_growth_beyond_the_tolerance():
    norms = [1.0, 1.005, 1.2, 1.3, 1.5, 1.49, 2.0, 2.5, 3.0, 3.5]
    w = ilc.DivergenceWatchdog(ilc.WatchdogOptions(after=3, tolerance=0.01))
    state = ilc.WatchdogState()
    count, last = 0, None
    for x in norms:
        grew = last is not None and x > 1.01 * last
        count = count + 1 if grew else 0
        last = x
        judged = w.judge(state, x)
        v = w.observe(state, x)
        assert (v.growth, v.growth_count, v.diverging) == (judged.growth, judged.growth_count, judged.diverging)
        assert (v.growth, v.growth_count, v.diverging, v.refuse) == (grew, count, count >= 3, False)
        assert state.growth == count and state.last_norm_2 == x
    assert pickle.loads(pickle.dumps(state)) == state
    with pytest.raises(ValueError, match=r"^watchdog after 0 must be at least 1$"):
        ilc.WatchdogOptions(after=0).validate()
    with pytest.raises(ValueError, match=r"policy 'stop' is not known"):
        ilc.WatchdogOptions(policy="stop")


def test_axis_learner_is_z_then_step_then_limits():
    rng = np.random.default_rng(1)
    r = np.sin(np.arange(N) / 7.0)
    limits = ilc.InputLimits(u_max=0.3, du_max=0.1)
    alg = kalman()
    axis = ilc.AxisLearner(alg, reference=r, limits=limits)
    assert np.array_equal(axis.reference, r) and axis.limits.u_max == 0.3 and axis.samples == N
    s = axis.initial_state()
    mine = alg.initial_state()
    sent = np.zeros(N)
    for k in range(6):
        y = r + 0.5 * rng.normal(size=N)
        up = axis.update(s, y)
        applied = sent  # the default applied input: what was sent
        rep = alg.step(mine, y - r, applied=None if np.array_equal(applied, mine.u) else applied)
        out, clip = limits.apply(applied, mine.u)
        assert up.report == rep and up.committed
        assert np.array_equal(up.output, out) and np.array_equal(s.output, out)
        assert up.clip.clipped == clip.clipped
        assert s.learning == mine
        sent = out
    assert pickle.loads(pickle.dumps(s)) == s
    c = s.copy()
    axis.update(c, r)
    assert c != s


def test_axis_learner_refuses_when_diverging_and_leaves_the_state():
    axis = ilc.AxisLearner(kalman(), watchdog=ilc.WatchdogOptions(after=2, tolerance=0.0, policy="refuse"))
    s = axis.initial_state()
    for k in range(2):
        assert axis.update(s, np.full(N, 0.1 * 10 ** k)).committed
    before = s.copy()
    up = axis.update(s, np.full(N, 100.0))
    assert up.watchdog.diverging and up.watchdog.refuse and not up.committed
    assert s == before


def test_axis_learner_errors_leave_the_state():
    axis = ilc.AxisLearner(kalman())
    s = axis.initial_state()
    axis.update(s, np.ones(N))
    before = s.copy()
    with pytest.raises(ValueError, match=r"^measured signal sample 2 is nan, expected a finite number$"):
        axis.update(s, np.r_[1.0, 1.0, np.nan, np.ones(N - 3)])
    with pytest.raises(ValueError, match=r"^measured signal has 3 samples, expected 50$"):
        axis.update(s, np.ones(3))
    assert s == before
    with pytest.raises(ValueError, match=r"reference"):
        ilc.AxisLearner(kalman(), reference=np.zeros(3))
