"""Example 4 in Python: two coupled axes, learned one by one and as a group (issue 15).

The plant couples the axes: y_i = g (u_i + r_i) + c g (u_j + r_j), g the paper's model (19), c the
coupling. Decentralised learning runs Algorithm 1 on each axis with the model g alone (two
AxisLearner); the group runs Algorithm 1 on the 2 x 2 transfer matrix (MimoKalmanIlc with one
gain per output, through GroupLearner), with the paper's weights (Section V-C) in both. On this
plant the decentralised design stalls: in the axes' difference mode the plant has only 1 - c of
the gain the model claims, so that mode is multiplied by 1 - (1 - c) kappa per trial, while the
group's model is the plant and the group's error falls to the noise in the first trials. The
group check (analyse_mimo_frequency at kappa = 1, the first trials) shows it: rho = 0 for the
group, about c for the decentralised design. This goes beyond the paper, which treats each joint
separately. Prints |e_k|_2 of each axis per trial and writes a figure of them.

Run: python3 examples/python/04_coupled_axes.py [--quick] [--out DIR]
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ilc  # noqa: E402
from plant import reference  # noqa: E402

COUPLING = 0.8


def models():
    """(the coupled plant P, the decentralised model diag(g, g)), g = model (19) of motor 1."""
    g = ilc.paper.motor_model(1)
    c = ilc.TransferFunction([COUPLING * b for b in g.num], g.den)
    return ilc.TransferMatrix([[g, c], [c, g]]), ilc.TransferMatrix.diagonal([g, g])


def run(n, trials, seed=15):
    """|e_k|_2 per trial and axis, decentralised and group: {name: (trials, 2) array}."""
    P, D = models()
    w = ilc.paper.lq_weights()
    r = np.concatenate([reference(n), -0.5 * reference(n)])  # axis 1 moves the other way
    rng = np.random.default_rng(seed)
    noise = np.sqrt(ilc.paper.r_n) * rng.standard_normal((trials, 2 * n))

    def plant(u):
        return P.filter(u + r, n)

    # Decentralised: Algorithm 1 per axis on the diagonal model (each axis alone).
    axes = [ilc.AxisLearner(ilc.KalmanIlc(ilc.make_lq(D.entry(j, j), w, n), ilc.paper.kalman_options()),
                            reference=r[j * n:(j + 1) * n]) for j in range(2)]
    states = [a.initial_state() for a in axes]
    # The group: Algorithm 1 on the transfer matrix, one gain per output.
    gw = ilc.MimoLqWeights(zeta=w.zeta, H=[w.H], delta_g=w.delta_g)
    k = ilc.paper.kalman_options()
    group = ilc.GroupLearner(
        ilc.MimoKalmanIlc(ilc.make_mimo_lq(P, gw, n),
                          ilc.MimoKalmanOptions(p0=k.p0, r_n=k.r_n, r_delta_d=k.r_delta_d)),
        2, reference=r)
    gs = group.initial_state()

    out = {"decentralised (SISO per axis)": np.zeros((trials, 2)), "group (MIMO)": np.zeros((trials, 2))}
    for t in range(trials):
        u = np.concatenate([s.output for s in states])
        y = plant(u) + noise[t]
        e = (y - r).reshape(2, n)
        out["decentralised (SISO per axis)"][t] = np.linalg.norm(e, axis=1)
        for j in range(2):
            axes[j].update(states[j], y[j * n:(j + 1) * n])
        y = plant(gs.output) + noise[t]
        out["group (MIMO)"][t] = np.linalg.norm((y - r).reshape(2, n), axis=1)
        group.update(gs, y)
    return out


def check():
    """The group's check of both designs on the coupled plant at kappa = 1 (frequency method)."""
    P, D = models()
    w = ilc.paper.lq_weights()
    gw = ilc.MimoLqWeights(zeta=w.zeta, H=[w.H])
    return {name: ilc.analyse_mimo_frequency(ilc.MimoKalmanMap(G, weights=gw, kappa_min=1.0, kappa_max=1.0), P)
            for name, G in (("decentralised", D), ("group", P))}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="n = 200, 12 trials")
    ap.add_argument("--out", default=".", help="directory of the figure")
    a = ap.parse_args()
    n, trials = (200, 12) if a.quick else (500, 30)
    res = run(n, trials)

    print(f"coupled plant y_i = g (u_i + r_i) + {COUPLING} g (u_j + r_j), n = {n}; |e_k|_2 of axis 0 / axis 1:")
    print("   k  " + "  ".join(f"{name:>29s}" for name in res))
    for t in range(trials):
        print(f"  {t:2d}  " + "  ".join(f"{v[t, 0]:14.4e} {v[t, 1]:14.4e}" for v in res.values()))
    for name, rep in check().items():
        print(f"check of the {name} design on the coupled plant (kappa = 1): "
              f"rho = {rep.rho:.6f}, norm = {rep.norm:.6f}, converges = {rep.converges}")

    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    k = np.arange(trials)
    for (name, v), marker in zip(res.items(), "xo"):
        for j in range(2):
            ax[j].semilogy(k, v[:, j], marker=marker, label=name)
    for j in range(2):
        ax[j].axhline(np.sqrt(ilc.paper.r_n * n), color="gray", ls=":", label="noise level")
        ax[j].set_title(f"axis {j}: |e_k|_2")
        ax[j].set_xlabel("iteration k")
        ax[j].grid(True, which="both", alpha=0.3)
    ax[1].legend(fontsize=8)
    fig.suptitle(f"Two coupled axes (coupling {COUPLING}): Algorithm 1 per axis vs on the group, n = {n}")
    fig.tight_layout()
    out = pathlib.Path(a.out) / "04_coupled_axes.png"
    fig.savefig(out, dpi=90)
    print("wrote", out)


if __name__ == "__main__":
    main()
