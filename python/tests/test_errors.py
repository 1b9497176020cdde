"""Bad input raises ValueError with the library's message (the whole string), and the state is
unchanged (the strong guarantee of step)."""

import numpy as np
import pytest

import ilc

N = 32
G = ilc.TransferFunction([0.0, 0.1], [1.0, -0.9])


def stepped(alg, k=2):
    s = alg.initial_state()
    for i in range(k):
        alg.step(s, np.sin(np.arange(alg.samples) + i))
    return s


@pytest.mark.parametrize("alg", [
    ilc.KalmanIlc(ilc.make_lq(G, ilc.paper.lq_weights(), N), ilc.KalmanOptions()),
    ilc.KalmanIlc(ilc.make_lq(G, ilc.paper.lq_weights(), N, backend="dense"), ilc.KalmanOptions(rule="kalman")),
    ilc.paper.traditional_ilc(N),
], ids=["structured", "dense", "traditional"])
@pytest.mark.parametrize("bad, applied, message", [
    (np.zeros(N - 1), None, "measured signal has 31 samples, expected 32"),
    (np.r_[np.zeros(5), np.nan, np.zeros(N - 6)], None, "measured signal sample 5 is nan, expected a finite number"),
    (np.zeros(N), np.zeros(N + 2), "applied input has 34 samples, expected 32"),
    (np.zeros(N), np.r_[np.inf, np.zeros(N - 1)], "applied input sample 0 is inf, expected a finite number"),
    (np.zeros((2, N)), None, "measured signal has shape (2, 32), expected a 1-D array"),
])
def test_bad_signals_raise_and_leave_the_state_unchanged(alg, bad, applied, message):
    s = stepped(alg)
    before = s.copy()
    u_view = s.u
    with pytest.raises(ValueError) as e:
        alg.step(s, bad, applied=applied)
    assert str(e.value) == message
    assert s == before
    assert np.array_equal(u_view, before.u)


@pytest.mark.parametrize("make, message", [
    (lambda: ilc.KalmanIlc(ilc.make_lq(G, ilc.paper.lq_weights(), N), ilc.KalmanOptions(p0=-1.0)),
     "p0 -1 must be a finite number > 0"),
    (lambda: ilc.KalmanIlc(ilc.make_lq(G, ilc.paper.lq_weights(), N), ilc.KalmanOptions(rule="fixed", kappa=1.5)),
     "kappa 1.5 must be in (0, 1]"),
    (lambda: ilc.KalmanOptions(r_n=0.0).validate(), "r_n 0 must be a finite variance > 0"),
    (lambda: ilc.KalmanOptions(rule="adaptve"), "rule 'adaptve' is not known, expected adaptive, fixed or kalman"),
    (lambda: ilc.make_lq(G, ilc.paper.lq_weights(), N, backend="fast"),
     "backend 'fast' is not known, expected auto, dense or structured"),
    (lambda: ilc.butterworth(2, 1.3), None),
    (lambda: ilc.TransferFunction([1.0], [0.0, 1.0]), None),
    (lambda: ilc.LqWeights(zeta=-1.0).validate(N), None),
    (lambda: ilc.make_lq(G, ilc.LqWeights(zeta=0.0), N), None),
    (lambda: ilc.make_lq(G, ilc.paper.lq_weights(), N).control(np.zeros(N + 1)), "z_hat has 33 samples, expected 32"),
    (lambda: ilc.estimate_noise_variance([np.zeros(3)]), None),
    (lambda: ilc.paper.motor_model(4), None),
])
def test_bad_parameters_raise_value_error_with_the_library_message(make, message):
    with pytest.raises(ValueError) as e:
        make()
    text = str(e.value)
    assert text and "\n" not in text
    if message is not None:
        assert text == message


def test_library_messages_are_passed_through_unchanged():
    # The same messages the C++ tests assert, reached from Python.
    with pytest.raises(ValueError, match=r"^Butterworth cutoff 1.3 must be in \(0, 1\) as a fraction of Nyquist$"):
        ilc.butterworth(2, 1.3)
    with pytest.raises(ValueError, match=r"zeta"):
        ilc.LqWeights(zeta=-1.0).validate(N)


def test_a_state_of_another_design_is_refused():
    a = ilc.KalmanIlc(ilc.make_lq(G, ilc.paper.lq_weights(), N), ilc.KalmanOptions())
    t = ilc.paper.traditional_ilc(N)
    s = stepped(t)
    before = s.copy()
    with pytest.raises(ValueError, match="learning state z_hat has 0 samples, expected 32"):
        a.step(s, np.zeros(N))
    assert s == before
    with pytest.raises(ValueError, match="learning state u has 32 samples, expected 16"):
        ilc.paper.traditional_ilc(16).validate(s)
