"""The design workflow from Python (issue 10's library): identification, excitation, the noise
estimate and the trial-to-trial map analysis of `ilc check`. Each against an independent numpy
computation (ARX by numpy.linalg.lstsq, rho and norm by numpy eig/svd of a dense T built from
the lifted matrices, r_n of simulated trials with known noise) and against the tool's own output
(`ilc excite`, `ilc identify --json`, `ilc noise --json`, `ilc check --json`) exactly.
test_bit_for_bit.py compares the same functions with a C++ program bit for bit."""

import json
import threading

import numpy as np
import pytest

import ilc
import numpy_reference as ref
from conftest import run
from machine import read_csv, write_csv
from test_threads import largest_gap_fraction

G = ilc.TransferFunction([0.0, 0.1], [1.0, -0.9])  # model (19)
P2 = ilc.TransferFunction([0.0, 0.06, 0.04], [1.0, -1.5, 0.7])  # lightly damped "true" plant
H = ilc.butterworth(2, 0.2)


def prbs(n, seed=3, band=0.5):
    return ilc.excitation(ilc.ExcitationOptions(samples=n, amplitude=1.0, kind="prbs", band=band, seed=seed))


# ---- identification ---------------------------------------------------------------------------

@pytest.mark.parametrize("na, nb, nk", [(1, 1, 1), (2, 2, 1), (2, 3, 2), (0, 4, 0), (3, 1, 3)])
def test_arx_equals_a_numpy_least_squares_solve(na, nb, nk):
    rng = np.random.default_rng(na * 100 + nb * 10 + nk)
    u = prbs(400, seed=nb + 7)
    y = P2.filter(u) + rng.normal(scale=0.01, size=400)
    r = ilc.identify_arx(u, y, ilc.ArxOrders(na=na, nb=nb, nk=nk))
    phi, rhs = ref.arx_regression(u, y, na, nb, nk)
    theta, *_ = np.linalg.lstsq(phi, rhs, rcond=None)
    assert r.equations == len(rhs)
    np.testing.assert_allclose(r.theta, theta, rtol=1e-10, atol=1e-12)
    a, b = theta[:na], theta[na:]
    assert r.model.den == pytest.approx([1.0, *a], rel=1e-10, abs=1e-12)
    assert r.model.num == pytest.approx([0.0] * nk + list(b), rel=1e-10, abs=1e-12)
    e = rhs - phi @ theta
    assert r.residual_variance == pytest.approx(e @ e / (len(rhs) - na - nb), rel=1e-9)
    assert r.prediction_fit_percent == pytest.approx(ref.nrmse_fit(rhs, phi @ theta), rel=1e-9)
    assert r.fit_percent == pytest.approx(ref.nrmse_fit(y, ref.simulate_arx(a, b, nk, u)), rel=1e-9)
    assert ilc.nrmse_fit_percent(y, ref.simulate_arx(a, b, nk, u)) == pytest.approx(r.fit_percent, rel=1e-9)


def test_arx_recovers_the_system_from_noise_free_data():
    u = prbs(300)
    r = ilc.identify_arx(u, P2.filter(u), ilc.ArxOrders(na=2, nb=2, nk=1))
    np.testing.assert_allclose(r.model.num, P2.num, atol=1e-12)
    np.testing.assert_allclose(r.model.den, P2.den, atol=1e-12)
    assert r.fit_percent == pytest.approx(100.0, abs=1e-8)
    # the paper's (19) form: NA = NB = NK = 1 gives num [0, b1], den [1, a1]
    r1 = ilc.identify_arx(u, G.filter(u))
    assert r1.model.num == pytest.approx([0.0, 0.1], abs=1e-13) and r1.model.den == pytest.approx([1.0, -0.9], abs=1e-13)


def test_model_error_model_equals_a_numpy_fir_fit():
    rng = np.random.default_rng(4)
    n, m = 600, 12
    u = prbs(n, seed=9)
    y = P2.filter(u) + rng.normal(scale=0.005, size=n)
    e = ilc.model_error_model(G, u, y, ilc.ModelErrorOptions(order=m, sigmas=2.0))
    eps = y - ref.simulate_arx([-0.9], [0.1], 1, u)
    phi = np.array([[u[t - j] if t - j >= 0 else 0.0 for j in range(m)] for t in range(n)])
    fir, *_ = np.linalg.lstsq(phi, eps, rcond=None)
    np.testing.assert_allclose(e.fir, fir, rtol=1e-9, atol=1e-12)
    v = eps - phi @ fir
    s2 = v @ v / (n - m)
    assert e.noise_variance == pytest.approx(s2, rel=1e-9)
    np.testing.assert_allclose(e.covariance, s2 * np.linalg.inv(phi.T @ phi), rtol=1e-8, atol=1e-15)
    b = ilc.relative_error_bound(e, G, 33)
    w = np.pi * np.arange(33) / 32
    ge = np.array([np.sum(fir * np.exp(-1j * wi * np.arange(m))) for wi in w])
    g = ref.response([0.0, 0.1], [1.0, -0.9], w)
    np.testing.assert_allclose(b.frequency, w / np.pi, rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.relative, np.abs(ge) / np.abs(g), rtol=1e-8)
    C = e.covariance
    c, s = np.cos(np.outer(w, np.arange(m))), np.sin(np.outer(w, np.arange(m)))
    sd = np.sqrt(np.einsum("ij,jk,ik->i", c, C, c) + np.einsum("ij,jk,ik->i", s, C, s))
    np.testing.assert_allclose(b.upper, (np.abs(ge) + 2.0 * sd) / np.abs(g), rtol=1e-8)
    band = w / np.pi <= 0.5
    assert ilc.max_in_band(b, 0.5) == np.max(b.upper[band])
    assert ilc.max_in_band(b, 0.5, with_margin=False) == np.max(b.relative[band])


def test_model_error_bound_finds_a_known_gain_error():
    # G0 = 1.1 G: |G0 - G| / |G| = 0.1 at every frequency; the FIR (order 60, 0.9^60 ~ 2e-3 of the
    # error's impulse response left out) recovers it and the 2-sigma bound lies above it.
    rng = np.random.default_rng(6)
    u = prbs(3000, seed=12, band=1.0)
    y = ilc.TransferFunction([0.0, 0.11], [1.0, -0.9]).filter(u) + rng.normal(scale=1e-3, size=3000)
    b = ilc.relative_error_bound(ilc.model_error_model(G, u, y, ilc.ModelErrorOptions(order=60)), G, 128)
    np.testing.assert_allclose(b.relative, 0.1, atol=0.01)
    assert np.all(b.upper >= 0.1) and ilc.max_in_band(b, 1.0) < 0.13


# ---- excitation -------------------------------------------------------------------------------

@pytest.mark.parametrize("band", [1.0, 0.3, 0.05])
def test_prbs_is_plus_minus_a_held_for_the_clock_period(band):
    u = ilc.excitation(ilc.ExcitationOptions(samples=999, amplitude=0.4, kind="prbs", band=band, seed=2))
    assert set(np.unique(u)) == {-0.4, 0.4}
    hold = int(np.ceil(1 / band))
    blocks = u[: len(u) // hold * hold].reshape(-1, hold)
    assert np.all(blocks == blocks[:, :1])  # constant within each clock period
    assert abs(np.mean(u)) < 0.1


def test_steps_and_multisine_stay_within_the_amplitude_and_the_band():
    n = 1000
    steps = ilc.excitation(ilc.ExcitationOptions(samples=n, amplitude=2.0, kind="steps", band=0.1, seed=4))
    assert np.max(np.abs(steps)) <= 2.0 and len(np.unique(steps)) > 10
    runs = np.diff(np.flatnonzero(np.diff(steps)))
    assert np.all(runs >= 10) and np.all(runs <= 20)  # held ceil(1/band) .. 2 ceil(1/band)
    ms = ilc.excitation(ilc.ExcitationOptions(samples=n, amplitude=1.5, kind="multisine", band=0.2, seed=4))
    assert np.max(np.abs(ms)) == pytest.approx(1.5, rel=1e-12)
    spectrum = np.abs(np.fft.rfft(ms))
    kmax = int(0.2 * n / 2)
    assert np.all(spectrum[1 : kmax + 1] > 1e-6 * spectrum.max())
    assert np.all(spectrum[kmax + 1 :] < 1e-9 * spectrum.max()) and spectrum[0] < 1e-9 * spectrum.max()
    # reproducible, and different per channel
    o = ilc.ExcitationOptions(samples=n, kind="multisine", band=0.2, seed=4, amplitude=1.5)
    assert np.array_equal(ilc.excitation(o, 0), ms) and not np.array_equal(ilc.excitation(o, 1), ms)


def test_excitation_equals_ilc_excite(tmp_path, ilc_cli):
    for kind in ("prbs", "steps", "multisine"):
        out = tmp_path / f"{kind}.csv"
        run([ilc_cli, "excite", "--samples", 500, "--amplitude", 0.25, "--kind", kind, "--band", 0.4,
             "--seed", 11, "--axes", "a,b,c", "--out", out])
        cols = read_csv(out)
        o = ilc.ExcitationOptions(samples=500, amplitude=0.25, kind=kind, band=0.4, seed=11)
        for channel, axis in enumerate("abc"):
            assert np.array_equal(cols[axis], ilc.excitation(o, channel)), (kind, axis)


# ---- the tool's identify and noise ------------------------------------------------------------

def test_identify_equals_ilc_identify_json(tmp_path, ilc_cli):
    rng = np.random.default_rng(1)
    u = {"a": prbs(800, seed=1), "b": prbs(800, seed=2, band=0.3)}
    y = {"a": P2.filter(u["a"]) + rng.normal(scale=0.01, size=800),
         "b": G.filter(u["b"]) + rng.normal(scale=0.02, size=800)}
    write_csv(tmp_path / "u.csv", u)
    write_csv(tmp_path / "y.csv", y)
    out = json.loads(run([ilc_cli, "identify", "--input", tmp_path / "u.csv", "--output", tmp_path / "y.csv",
                          "--order", "2,2", "--delay", "1", "--json"]))
    assert [o["axis"] for o in out] == ["a", "b"]
    for o in out:
        r = ilc.identify_arx(u[o["axis"]], y[o["axis"]], ilc.ArxOrders(na=2, nb=2, nk=1))
        assert list(o) == ["axis", "num", "den", "fit_percent", "residual_variance"]
        assert (o["num"], o["den"], o["fit_percent"], o["residual_variance"]) == \
            (r.model.num, r.model.den, r.fit_percent, r.residual_variance)


def test_noise_variance_of_simulated_trials_with_known_noise(tmp_path, ilc_cli):
    """m trials of the same input through the same plant and disturbance, with white noise of a
    known variance: the estimate equals numpy's pooled variance and lies near the truth."""
    n, m, r_n = 2000, 6, 3e-4
    rng = np.random.default_rng(8)
    u = prbs(n, seed=5)
    d = 0.05 * np.sin(np.arange(n) * 0.01)
    trials = [P2.filter(u) + d + rng.normal(scale=np.sqrt(r_n), size=n) for _ in range(m)]
    e = ilc.estimate_noise_variance(trials)
    y = np.stack(trials)
    pooled = np.sum((y - y.mean(axis=0)) ** 2) / (n * (m - 1))
    assert e.r_n == pytest.approx(pooled, rel=1e-12)
    assert e.degrees == n * (m - 1) and e.relative_std == pytest.approx(np.sqrt(2 / e.degrees), rel=1e-15)
    assert abs(e.r_n - r_n) < 4 * e.relative_std * r_n
    # m = 2: the mean square of the difference, halved
    e2 = ilc.estimate_noise_variance(trials[:2])
    assert e2.r_n == pytest.approx(np.mean((trials[1] - trials[0]) ** 2) / 2, rel=1e-12)
    # the tool reads the same trials from files and gives the same numbers
    paths = []
    for j, t in enumerate(trials):
        paths.append(tmp_path / f"y{j}.csv")
        write_csv(paths[-1], {"x": t, "z": 2 * t})
    out = json.loads(run([ilc_cli, "noise", "--measured", *paths, "--json"]))
    assert out[0] == {"axis": "x", "r_n": e.r_n, "degrees": e.degrees, "relative_std": e.relative_std}
    assert out[1]["axis"] == "z" and out[1]["r_n"] == ilc.estimate_noise_variance([2 * t for t in trials]).r_n


# ---- the trial-to-trial map (check) -----------------------------------------------------------

NUM, DEN = [0.0, 0.1], [1.0, -0.9]
HND = ref.butterworth(2, 0.2)


@pytest.mark.parametrize("plant", [([0.0, 0.1], [1.0, -0.9]), ([0.0, 0.12], [1.0, -0.88]),
                                   ([0.0, 0.06, 0.04], [1.0, -1.5, 0.7])])
@pytest.mark.parametrize("kappa", [0.13, 0.6, 1.0])
def test_lifted_kalman_map_equals_dense_numpy(plant, kappa):
    n = 40
    P = ilc.TransferFunction(*plant)
    T = ilc.lifted_trial_map(ilc.KalmanMap(G, zeta=1e3, H=H), P, n, kappa)
    expected = ref.kalman_trial_map((NUM, DEN), HND, 1e3, plant, kappa, n)
    np.testing.assert_allclose(T, expected, rtol=0, atol=1e-9 * max(1.0, np.max(np.abs(expected))))
    if plant == (NUM, DEN):  # P = G: T = (1 - kappa) I
        np.testing.assert_allclose(T, (1 - kappa) * np.eye(n), atol=1e-9)


def test_lifted_traditional_map_equals_dense_numpy():
    n = 40
    for Hq, hq in ((H, HND), (None, None)):
        T = ilc.lifted_trial_map(ilc.TraditionalMap(Hq=Hq, l_gain=0.9, l_shift=4), P2, n)
        np.testing.assert_allclose(T, ref.traditional_trial_map(hq, 0.9, 4, (P2.num, P2.den), n), atol=1e-12)


@pytest.mark.parametrize("which", ["kalman", "fixed", "traditional"])
def test_rho_and_norm_equal_numpy_eig_and_svd(which):
    n = 48
    kmin = ilc.kappa_infinity(5e-5, 1e-6)
    plant = (P2.num, P2.den)
    if which == "traditional":
        tmap = ilc.TraditionalMap(Hq=H, l_gain=0.9, l_shift=4)
        Ts = {1.0: ref.traditional_trial_map(HND, 0.9, 4, plant, n)}
    else:
        lo, hi = (kmin, 1.0) if which == "kalman" else (0.5, 0.5)
        tmap = ilc.KalmanMap(G, zeta=1e3, H=H, kappa_min=lo, kappa_max=hi)
        Ts = {k: ref.kalman_trial_map((NUM, DEN), HND, 1e3, plant, k, n) for k in (lo, hi)}
    r = ilc.analyse_lifted(tmap, P2, n)
    rho = max(np.max(np.abs(np.linalg.eigvals(T))) for T in Ts.values())
    norm = max(np.linalg.norm(T, 2) for T in Ts.values())
    assert r.method == "lifted"
    assert r.rho == pytest.approx(rho, rel=1e-9) and r.norm == pytest.approx(norm, rel=1e-9)
    assert r.converges == (rho < 1) and r.monotonic == (norm < 1)
    if which != "traditional":
        assert r.kappa_norm == max(Ts, key=lambda k: np.linalg.norm(Ts[k], 2))


def test_frequency_response_and_frequency_analysis_equal_numpy():
    w = np.linspace(0, np.pi, 20001)
    np.testing.assert_allclose(ilc.frequency_response(P2, w), ref.response(P2.num, P2.den, w), rtol=1e-12)
    assert ilc.frequency_response(P2, 0.3) == ilc.frequency_response(P2, np.array([0.3]))[0]
    g, p = ref.response(NUM, DEN, w), ref.response(P2.num, P2.den, w)
    h2 = np.abs(ref.response(*HND, w)) ** 2
    kmin = ilc.kappa_infinity(5e-5, 1e-6)
    kal = ilc.KalmanMap(G, zeta=1e3, H=H, kappa_min=kmin, kappa_max=1.0)
    M = 1e3 * h2 * np.conj(g)
    t = {k: 1 - k * (1 + p * M) / (1 + 1e3 * h2 * np.abs(g) ** 2) for k in (kmin, 1.0)}
    for k in t:
        np.testing.assert_allclose(ilc.trial_map_response(kal, P2, w, kappa=k), t[k], rtol=1e-10, atol=1e-13)
    r = ilc.analyse_frequency(kal, P2)
    sup = max(np.max(np.abs(v)) for v in t.values())
    assert r.method == "frequency" and r.rho == r.norm
    assert r.norm == pytest.approx(sup, rel=1e-6) and r.norm >= sup * (1 - 1e-12)
    trad = ilc.TraditionalMap(Hq=H, l_gain=0.9, l_shift=4)
    tt = h2 * (1 - 0.9 * np.exp(4j * w) * p)
    np.testing.assert_allclose(ilc.trial_map_response(trad, P2, w), tt, rtol=1e-10, atol=1e-13)
    assert ilc.analyse_frequency(trad, P2).norm == pytest.approx(np.max(np.abs(tt)), rel=1e-6)


def test_summarize_model_equals_numpy_roots():
    s = ilc.summarize_model(P2)
    roots = sorted(np.roots(P2.den), key=lambda z: (-abs(z), z.imag))
    assert len(s.poles) == 2
    np.testing.assert_allclose(sorted(s.poles, key=lambda z: (-abs(z), z.imag)), roots, rtol=1e-12)
    assert s.stable and s.delay == 1 and s.static_gain == pytest.approx(0.1 / 0.2, rel=1e-12)
    assert not ilc.summarize_model(ilc.TransferFunction([0.0, 0.0, 1.0], [1.0, -1.1])).stable
    assert ilc.summarize_model(ilc.TransferFunction([0.0, 0.0, 1.0], [1.0, -1.1])).delay == 2


CHECK_JOB = """samples: {n}
axes:
  - name: j1
    model: {{num: [0.0, 0.1], den: [1.0, -0.9]}}
    algorithm: adaptive
    zeta: 1000
    weight_filter: {{order: 2, cutoff: 0.2}}
    r_n: 5.0e-5
    r_delta_d: 1.0e-6
    delta_g: 0.5
  - name: j2
    model: {{num: [0.0, 0.1], den: [1.0, -0.9]}}
    algorithm: fixed_gain
    kappa: 0.7
    zeta: 100
  - name: j3
    algorithm: traditional
    q_filter: {{order: 2, cutoff: 0.2}}
    l_filter: {{gain: 0.9, shift: 4}}
"""


@pytest.mark.parametrize("n", [60, 1500])
def test_analysis_equals_ilc_check_json(tmp_path, ilc_cli, n):
    """The maps of `ilc check` built from the job's values, analysed from Python: the tool's JSON
    numbers exactly (lifted at n = 60, frequency at n = 1500, the automatic choice)."""
    (tmp_path / "job.yaml").write_text(CHECK_JOB.format(n=n))
    plant = "0,0.06,0.04/1,-1.5,0.7"
    out = json.loads(run([ilc_cli, "check", tmp_path / "job.yaml", "--json", "--plant", f"j1={plant}",
                          "--plant", f"j3={plant}"]))
    job = ilc.Job.load(str(tmp_path / "job.yaml"))
    a1, a2 = job.axis("j1"), job.axis("j2")
    maps = {
        "j1": ilc.KalmanMap(ilc.TransferFunction(a1["num"], a1["den"]), zeta=a1["zeta"], H=ilc.butterworth(2, 0.2),
                            kappa_min=ilc.kappa_infinity(a1["r_n"], a1["r_delta_d"]), kappa_max=1.0),
        "j2": ilc.KalmanMap(ilc.TransferFunction(a2["num"], a2["den"]), zeta=a2["zeta"],
                            kappa_min=a2["kappa"], kappa_max=a2["kappa"]),
        "j3": ilc.TraditionalMap(Hq=ilc.butterworth(2, 0.2), l_gain=0.9, l_shift=4),
    }
    plants = {"model": G, plant: P2}
    assert [(o["axis"], o["plant"]) for o in out] == [("j1", "model"), ("j1", plant), ("j2", "model"), ("j3", plant)]
    for o in out:
        r = ilc.analyse_trial_map(maps[o["axis"]], plants[o["plant"]], n)
        assert r.method == ("lifted" if n <= ilc.kLiftedMaxSamples else "frequency") == o["method"]
        kmap = maps[o["axis"]]
        kmin, kmax = (kmap.kappa_min, kmap.kappa_max) if isinstance(kmap, ilc.KalmanMap) else (None, None)
        assert o == {"axis": o["axis"], "plant": o["plant"], "method": r.method, "rho": r.rho, "norm": r.norm,
                     "converges": r.converges, "monotonic": r.monotonic, "kappa_min": kmin, "kappa_max": kmax}


def test_lifted_and_frequency_agree_on_a_long_trial():
    # The second-largest singular value of the lifted T tends to the frequency supremum; the
    # largest may carry start/end modes (docs/tuning.md). On (19) with its own model both give 1 - kappa.
    kal = ilc.KalmanMap(G, zeta=1e3, H=H, kappa_min=0.2, kappa_max=0.2)
    assert ilc.analyse_lifted(kal, G, 200).norm == pytest.approx(0.8, abs=1e-9)
    assert ilc.analyse_frequency(kal, G).norm == pytest.approx(0.8, abs=1e-12)
    r = ilc.analyse_trial_map(kal, ilc.TransferFunction([0.0, 0.11], [1.0, -0.9]), 400, method="lifted")
    f = ilc.analyse_trial_map(kal, ilc.TransferFunction([0.0, 0.11], [1.0, -0.9]), 400, method="frequency")
    assert r.method == "lifted" and f.method == "frequency"
    assert r.rho == pytest.approx(f.rho, rel=2e-3)


# ---- errors, threads ---------------------------------------------------------------------------

@pytest.mark.parametrize("call, message", [
    (lambda: ilc.identify_arx(np.ones(10), np.ones(9)), r"size|length|samples"),
    (lambda: ilc.identify_arx(np.zeros(100), np.ones(100)), r"excite|rank"),
    (lambda: ilc.identify_arx(np.ones(50), np.ones(50), ilc.ArxOrders(na=-1)), r"na"),
    (lambda: ilc.identify_arx(np.r_[np.ones(20), np.nan], np.ones(21)), r"nan"),
    (lambda: ilc.excitation(ilc.ExcitationOptions(samples=1)), r"samples"),
    (lambda: ilc.excitation(ilc.ExcitationOptions(amplitude=0.0)), r"amplitude"),
    (lambda: ilc.ExcitationOptions(kind="chirp"), r"^excitation kind 'chirp' is not known, expected prbs, steps or multisine$"),
    (lambda: ilc.lifted_trial_map(ilc.TraditionalMap(), G, 1), r"samples 1 must be >= 2"),
    (lambda: ilc.lifted_trial_map(ilc.KalmanMap(G), G, 10, kappa=1.5), r"kappa"),
    (lambda: ilc.analyse_lifted(ilc.KalmanMap(G, kappa_min=0.9, kappa_max=0.1), G, 10), r"kappa_min"),
    (lambda: ilc.analyse_trial_map(ilc.KalmanMap(G), G, 10, method="exact"), r"^method 'exact' is not known"),
    (lambda: ilc.max_in_band(ilc.relative_error_bound(ilc.model_error_model(G, prbs(100), G.filter(prbs(100)),
                                                                              ilc.ModelErrorOptions(order=5)), G), 0.0),
     r"band"),
    (lambda: ilc.identify_arx(np.ones((2, 5)), np.ones((2, 5))), r"^input u has shape \(2, 5\), expected a 1-D array$"),
])
def test_bad_input_raises_value_error_with_the_librarys_message(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_long_analyses_release_the_gil():
    kal = ilc.KalmanMap(G, zeta=1e3, H=H, kappa_min=0.2, kappa_max=1.0)
    assert largest_gap_fraction(lambda: ilc.analyse_lifted(kal, P2, 150), 3) < 0.5
    u = prbs(60_000)
    y = P2.filter(u) + np.random.default_rng(2).normal(scale=0.01, size=u.size)
    assert largest_gap_fraction(lambda: ilc.identify_arx(u, y, ilc.ArxOrders(na=4, nb=4)), 3) < 0.5


def test_two_threads_analyse_at_once_with_the_serial_results():
    kal = ilc.KalmanMap(G, zeta=1e3, H=H, kappa_min=0.2, kappa_max=1.0)
    results = [None, None]
    plants = [P2, ilc.TransferFunction([0.0, 0.12], [1.0, -0.88])]

    def body(i):
        results[i] = ilc.analyse_lifted(kal, plants[i], 120)

    threads = [threading.Thread(target=body, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i in range(2):
        s = ilc.analyse_lifted(kal, plants[i], 120)
        assert (results[i].rho, results[i].norm) == (s.rho, s.norm)
