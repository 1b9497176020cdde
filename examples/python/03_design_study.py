"""Example 3: a design study of r_Delta_d (Algorithm 1, step 2).

Sweeps the design's r_Delta_d with r_n fixed at the paper's 5e-5 and shows, for each value, the
steady-state gain kappa_inf of the recursion (Section III; (17) corrected) and the final error of
Algorithm 1 in simulation (the plant of example 1 with its model error and noise). A small
r_Delta_d gives a small kappa_inf (slow, careful learning, low noise in u); a large one keeps
kappa near 1 (fast, noisy). The figure marks the paper's 1e-6.

Run: python3 examples/python/03_design_study.py [--quick] [--out DIR]
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ilc  # noqa: E402
from plant import reference, true_plant  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer values, n = 200, 10 trials")
    ap.add_argument("--out", default=".", help="directory of the figure")
    a = ap.parse_args()
    n, trials, values = (200, 10, 7) if a.quick else (500, 30, 17)
    r_n = ilc.paper.r_n
    sweep = np.logspace(-9, -3, values)
    lq = ilc.make_lq(ilc.paper.motor_model(1), ilc.paper.lq_weights(), n)
    r = reference(n)
    kappa_inf, final, final_std = [], [], []
    for r_delta_d in sweep:
        kappa_inf.append(ilc.kappa_infinity(r_n, r_delta_d))
        alg = ilc.KalmanIlc(lq, ilc.KalmanOptions(rule="adaptive", p0=ilc.paper.p0, r_n=r_n, r_delta_d=r_delta_d))
        # mean over the last third of the trials and three noise seeds
        ends = []
        for seed in (1, 2, 3):
            recs = ilc.simulate(alg, true_plant(), trials=trials, reference=r, r_n=r_n, seed=seed)
            ends += [rec.true_norm_2 for rec in recs[-max(1, trials // 3):]]
        final.append(np.mean(ends))
        final_std.append(np.std(ends))
        print(f"r_delta_d {r_delta_d:9.3g}: kappa_inf {kappa_inf[-1]:.4f}, final |z|_2 {final[-1]:.4f}")

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ax[0].semilogx(sweep, kappa_inf, "o-")
    ax[0].set_ylabel("kappa_inf")
    ax[0].set_title(f"steady-state gain (r_n = {r_n:g})")
    ax[1].errorbar(sweep, final, yerr=final_std, fmt="o-", capsize=3)
    ax[1].set_xscale("log")
    ax[1].set_ylabel(f"|z|_2, mean of the last {max(1, trials // 3)} of {trials} trials")
    ax[1].set_title("final true error of Algorithm 1")
    ax[1].axhline(np.sqrt(r_n * n), color="gray", ls=":", label="noise level sqrt(n r_n)")
    ax[1].legend(fontsize=8)
    for x in ax:
        x.axvline(ilc.paper.r_delta_d, color="gray", ls="--")
        x.set_xlabel("r_Delta_d (dashed: the paper's 1e-6)")
        x.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    out = pathlib.Path(a.out) / "03_design_study.png"
    fig.savefig(out, dpi=90)
    print("wrote", out)


if __name__ == "__main__":
    main()
