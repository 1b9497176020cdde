"""Independent numpy computations of the paper's formulas at small n: dense lifted matrices built
here from the Markov parameters of the difference equations, and the update laws written out
from the paper's equations. Nothing here calls the library."""

import numpy as np


def markov(num, den, n):
    """g(0..n-1) of B(q^-1)/A(q^-1): the impulse response of the difference equation."""
    num = np.asarray(num, float) / den[0]
    den = np.asarray(den, float) / den[0]
    g = np.zeros(n)
    for t in range(n):
        acc = num[t] if t < len(num) else 0.0
        for i in range(1, min(t, len(den) - 1) + 1):
            acc -= den[i] * g[t - i]
        g[t] = acc
    return g


def lifted(num, den, n):
    g = markov(num, den, n)
    m = np.zeros((n, n))
    for i in range(n):
        m[i, : i + 1] = g[i::-1]
    return m


def butterworth(order, cutoff):
    """Analogue Butterworth poles pre-warped to 2 tan(pi cutoff / 2), the bilinear transform
    s = 2 (1 - q^-1)/(1 + q^-1), unit static gain: (num, den) in powers of q^-1."""
    wc = 2.0 * np.tan(np.pi * cutoff / 2.0)
    k = np.arange(1, order + 1)
    poles = wc * np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))
    zpoles = (2.0 + poles) / (2.0 - poles)
    den = np.real(np.poly(zpoles))
    num = np.real(np.poly(-np.ones(order)))
    num *= den.sum() / num.sum()
    return num, den


def shift(gain, s, n):
    """(L e)(t) = gain e(t + s), e = 0 outside 0..n-1."""
    m = np.zeros((n, n))
    for t in range(n):
        if 0 <= t + s < n:
            m[t, t + s] = gain
    return m


class DenseAlgorithm1:
    """Algorithm 1 (and its fixed/kalman variants) from (5), (12), (13) and step 5(c)."""

    def __init__(self, G, H, zeta, delta_g, p0, r_n, r_delta_d, rule="adaptive", kappa=0.99):
        n = G.shape[0]
        self.G = G
        Wu_inv = H @ H.T
        self.M = Wu_inv @ G.T * zeta
        self.S = np.eye(n) + G @ self.M
        self.delta_g, self.r_n, self.r_delta_d = delta_g, r_n, r_delta_d
        self.rule, self.kappa = rule, kappa
        self.u = np.zeros(n)
        self.z = np.zeros(n)
        self.p = p0

    def step(self, y, applied=None):
        ua = self.u if applied is None else applied
        kappa = self.kappa if self.rule == "fixed" else self.p / (self.p + self.r_n)
        z_next = self.z + np.linalg.solve(self.S, kappa * (y - self.z) - self.G @ (ua - self.u))
        u_next = -self.M @ z_next
        report = {"kappa": kappa, "p": None, "r_delta": None}
        if self.rule != "fixed":
            r_delta = self.r_delta_d
            if self.rule == "adaptive":
                d = self.G @ (self.delta_g * (u_next - ua))
                r_delta += d @ d / (len(y) - 1)
            report.update(p=self.p, r_delta=r_delta)
            self.p = self.p * self.r_n / (self.p + self.r_n) + r_delta
        self.z, self.u = z_next, u_next
        return report


class DenseFullCovariance:
    """(6a)-(6c) with (12), (13)."""

    def __init__(self, G, H, zeta, P0, R_n, R_dd):
        n = G.shape[0]
        self.G = G
        self.M = (H @ H.T) @ G.T * zeta
        self.S = np.eye(n) + G @ self.M
        self.P, self.R_n, self.R_dd = P0.copy(), R_n, R_dd
        self.u = np.zeros(n)
        self.z = np.zeros(n)

    def step(self, y):
        P = self.P
        K = P @ np.linalg.inv(P + self.R_n)
        self.z = self.z + np.linalg.solve(self.S, K @ (y - self.z))
        self.u = -self.M @ self.z
        self.P = P + self.R_dd - P @ np.linalg.inv(P + self.R_n) @ P
        return K


def traditional_step(Q, L, u, y):
    """(14): u_{k+1} = Q (u_k + L e_k), e_k = -y_k."""
    return Q @ (u + L @ (-y))


def arx_regression(u, y, na, nb, nk):
    """The ARX regression of System Identification Toolbox's `arx`, written out: the rows t whose
    regressors [-y(t-1)..-y(t-na), u(t-nk)..u(t-nk-nb+1)] lie inside the record."""
    start = max(na, nk + nb - 1)
    rows = [[-y[t - i] for i in range(1, na + 1)] + [u[t - nk - j] for j in range(nb)]
            for t in range(start, len(y))]
    return np.array(rows), np.asarray(y[start:], float)


def simulate_arx(a, b, nk, u):
    """y(t) = -a_1 y(t-1) - ... + b_1 u(t-nk) + ... from rest, as a plain loop."""
    y = np.zeros(len(u))
    for t in range(len(u)):
        acc = 0.0
        for i, ai in enumerate(a, start=1):
            if t - i >= 0:
                acc -= ai * y[t - i]
        for j, bj in enumerate(b):
            if t - nk - j >= 0:
                acc += bj * u[t - nk - j]
        y[t] = acc
    return y


def nrmse_fit(y, y_model):
    return 100.0 * (1.0 - np.linalg.norm(y - y_model) / np.linalg.norm(y - np.mean(y)))


def kalman_trial_map(G, H, zeta, P, kappa, n):
    """T(kappa) = I - kappa S^-1 (I + P M), S = I + G M, M = H H^T G^T zeta, from lifted matrices
    built here ((12)-(13) with a true plant P). G, H, P are (num, den) pairs; H may be None."""
    g, p = lifted(*G, n), lifted(*P, n)
    hh = np.eye(n) if H is None else lifted(*H, n) @ lifted(*H, n).T
    M = hh @ g.T * zeta
    S = np.eye(n) + g @ M
    return np.eye(n) - kappa * np.linalg.solve(S, np.eye(n) + p @ M)


def traditional_trial_map(Hq, gain, s, P, n):
    """T = Q (I - L P) of (14), Q = H_q H_q^T, L = gain q^s."""
    q = np.eye(n) if Hq is None else lifted(*Hq, n) @ lifted(*Hq, n).T
    return q @ (np.eye(n) - shift(gain, s, n) @ lifted(*P, n))


def response(num, den, w):
    """B(e^{-iw}) / A(e^{-iw}) on an array of frequencies."""
    z = np.exp(-1j * np.asarray(w))
    return np.polyval(np.asarray(num, float)[::-1], z) / np.polyval(np.asarray(den, float)[::-1], z)
