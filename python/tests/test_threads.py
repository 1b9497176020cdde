"""The GIL is released during step, make_lq and simulate.

How it is told: a worker thread makes the call, recording its perf_counter interval, while the
main thread runs a Python loop that records perf_counter at each turn. With the GIL held by the
call, the main thread cannot run during it: the call's interval holds one gap of main-thread
ticks nearly as long as the call itself. With the GIL released, the main thread ticks all along
the call. (Comparing the threads' intervals with each other would not tell: a thread can read its
clock and then wait for the GIL.) Two axes stepped at once must also give the serial results."""

import sys
import threading
import time

import numpy as np
import pytest

import ilc

G = ilc.TransferFunction([0.0, 0.1], [1.0, -0.9])
N = 400_000


def largest_gap_fraction(call, repeats, reduce=min):
    """For each of `repeats` calls in a worker thread: the largest gap between main-thread
    ticks inside the call's interval, as a fraction of the interval. Returns the smallest (or,
    with reduce=max, the largest)."""
    intervals, ticks = [], []
    done = threading.Event()

    def worker():
        try:
            for _ in range(repeats):
                t0 = time.perf_counter()
                call()
                intervals.append((t0, time.perf_counter()))
        finally:
            done.set()

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    try:
        t = threading.Thread(target=worker)
        t.start()
        while not done.is_set():
            ticks.append(time.perf_counter())
        t.join()
    finally:
        sys.setswitchinterval(old)
    assert len(intervals) == repeats
    ticks = np.array(ticks)
    fractions = []
    for t0, t1 in intervals:
        inside = np.concatenate([[t0], ticks[(ticks > t0) & (ticks < t1)], [t1]])
        fractions.append(np.max(np.diff(inside)) / (t1 - t0))
    return reduce(fractions)


def test_the_detector_sees_a_call_that_holds_the_gil():
    # TransferFunction.filter keeps the GIL (a short O(n) filter): the detector must see it. The
    # largest over the calls: on a loaded machine the worker can wait for the GIL after the call
    # returns, long enough to halve one call's fraction.
    x = np.ones(2_000_000)
    assert largest_gap_fraction(lambda: G.filter(x), 4, reduce=max) > 0.5


def test_step_releases_the_gil():
    alg = ilc.KalmanIlc(ilc.make_lq(G, ilc.paper.lq_weights(), N), ilc.paper.kalman_options())
    s = alg.initial_state()
    y = np.sin(np.arange(N) * 0.001)
    assert largest_gap_fraction(lambda: alg.step(s, y), 6) < 0.5


@pytest.mark.parametrize("call", ["make_lq", "simulate"])
def test_make_lq_and_simulate_release_the_gil(call):
    if call == "make_lq":
        f = lambda: ilc.make_lq(G, ilc.paper.lq_weights(), 350, backend="dense")  # noqa: E731
    else:
        alg = ilc.KalmanIlc(ilc.make_lq(G, ilc.paper.lq_weights(), N // 4), ilc.paper.kalman_options())
        f = lambda: ilc.simulate(alg, G, trials=3, r_n=1e-6)  # noqa: E731
    assert largest_gap_fraction(f, 6) < 0.5


def test_two_threads_stepping_two_axes_give_the_serial_results():
    algs = [ilc.KalmanIlc(ilc.make_lq(G, ilc.paper.lq_weights(), N), ilc.paper.kalman_options()),
            ilc.paper.traditional_ilc(N)]
    ys = [np.sin(np.arange(N) * 0.001 * (i + 1)) for i in range(2)]
    states = [a.initial_state() for a in algs]
    reports = [[], []]
    barrier = threading.Barrier(2)

    def body(i):
        barrier.wait()
        for _ in range(4):
            reports[i].append(algs[i].step(states[i], ys[i]))

    threads = [threading.Thread(target=body, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for i in range(2):
        s = algs[i].initial_state()
        serial = [algs[i].step(s, ys[i]) for _ in range(4)]
        assert serial == reports[i] and s == states[i]


def test_a_state_in_use_by_another_thread_is_refused():
    # While one thread steps a state without the GIL, reading it from another raises RuntimeError
    # instead of racing; afterwards it reads normally.
    n = 1_000_000
    alg = ilc.KalmanIlc(ilc.make_lq(G, ilc.paper.lq_weights(), n), ilc.paper.kalman_options())
    s = alg.initial_state()
    y = np.ones(n)
    done = threading.Event()
    t = threading.Thread(target=lambda: ([alg.step(s, y) for _ in range(8)], done.set()))
    refused = 0
    t.start()
    while not done.is_set():
        try:
            s.p
        except RuntimeError as e:
            assert str(e) == "the learning state is being stepped in another thread; use one state per thread"
            refused += 1
    t.join()
    assert refused > 0
    assert s.iteration == 8
    assert s == s.copy()
