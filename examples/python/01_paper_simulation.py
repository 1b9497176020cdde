"""Example 1 in Python: the paper's comparison (Section V-D) in simulation.

Algorithm 1 (adaptive kappa_k), the same with kappa fixed at 0.99, and the traditional ILC (14)
(Q = 2nd-order Butterworth at 0.2, zero phase; L = 0.9 q^4) learn on the paper's design
(Section V-C, model (19)) against a plant with an unmodelled resonance, with measurement noise
of variance r_n. Writes a figure of |z_k|_inf, |z_k|_2 and kappa_k in the manner of Fig. 5/6.

Run: python3 examples/python/01_paper_simulation.py [--quick] [--out DIR]
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ilc  # noqa: E402
from plant import reference, true_plant  # noqa: E402


def run(n, trials, seed=2002):
    lq = ilc.make_lq(ilc.paper.motor_model(1), ilc.paper.lq_weights(), n)
    algorithms = {
        "adaptive (Algorithm 1)": ilc.KalmanIlc(lq, ilc.paper.kalman_options("adaptive")),
        "fixed kappa = 0.99": ilc.KalmanIlc(lq, ilc.paper.kalman_options("fixed")),
        "traditional (14)": ilc.paper.traditional_ilc(n),
    }
    r = reference(n)
    return {name: ilc.simulate(alg, true_plant(), trials=trials, reference=r, r_n=ilc.paper.r_n, seed=seed)
            for name, alg in algorithms.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="n = 200, 8 trials")
    ap.add_argument("--out", default=".", help="directory of the figure")
    a = ap.parse_args()
    n, trials = (200, 8) if a.quick else (500, 30)
    results = run(n, trials)

    print(f"n = {n}, r_n = {ilc.paper.r_n} (noise |n|_2 ~ {np.sqrt(ilc.paper.r_n * n):.3f}); true |z_k|_2:")
    for name, recs in results.items():
        print(f"  {name:24s}", " ".join(f"{rec.true_norm_2:.4f}" for rec in recs[:: max(1, trials // 8)]))
    print(f"p_inf = {ilc.p_infinity(ilc.paper.r_n, ilc.paper.r_delta_d):.4g}, "
          f"kappa_inf = {ilc.kappa_infinity(ilc.paper.r_n, ilc.paper.r_delta_d):.4f}")

    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    k = np.arange(trials)
    for (name, recs), marker in zip(results.items(), "xos"):
        ax[0].semilogy(k, [rec.true_norm_inf for rec in recs], marker=marker, label=name)
        ax[1].semilogy(k, [rec.true_norm_2 for rec in recs], marker=marker, label=name)
        if recs[0].report.kappa is not None:
            ax[2].plot(k, [rec.report.kappa for rec in recs], marker=marker, label=name)
    ax[2].axhline(ilc.kappa_infinity(ilc.paper.r_n, ilc.paper.r_delta_d), color="gray", ls="--",
                  label="kappa_inf (Section III)")
    ax[0].set_title("|z_k|_inf (true error)")
    ax[1].set_title("|z_k|_2 (true error)")
    ax[1].axhline(np.sqrt(ilc.paper.r_n * n), color="gray", ls=":", label="noise level")
    ax[2].set_title("kappa_k")
    for x in ax:
        x.set_xlabel("iteration k")
        x.grid(True, which="both", alpha=0.3)
    ax[1].legend(fontsize=8)
    ax[2].legend(fontsize=8)
    fig.suptitle(f"The paper's design (19) on a plant with an unmodelled resonance, n = {n}")
    fig.tight_layout()
    out = pathlib.Path(a.out) / "01_paper_simulation.png"
    fig.savefig(out, dpi=90)
    print("wrote", out)


if __name__ == "__main__":
    main()
