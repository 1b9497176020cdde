#!/usr/bin/env python3
"""Figures of the robot experiment, drawn from its CSV files.

usage: plot_experiment.py DIR   (DIR holds iterations.csv and path.csv; the PNGs go there)

fig5_kappa.png        kappa_k per motor, adaptive ILC (the paper's Fig. 5), with the run that
                      uses a too large r_Delta_d dashed
fig6_motor_error.png  |y_k|_inf and |y_k|_2 of the motor-side error per iteration for the three
                      algorithms (Fig. 6): rows motors, columns exp 1 inf, exp 1 2, exp 2 inf, exp 2 2;
                      dotted: the fixed gain with only that motor learning
arm_vs_motor.png      motor-side beside arm-side |.|_2 per iteration, and the wrist-centre path error
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MARKERS = {"adaptive": ("x", "C0"), "fixed_gain": ("o", "C1"), "traditional": ("D", "C2"),
           "adaptive_large_rdd": ("+", "C3"), "fixed_gain_alone": ("o", "C1")}
LABELS = {"adaptive": "adaptive", "fixed_gain": "adaptive, kappa = 0.99 fixed",
          "traditional": "traditional (14)", "adaptive_large_rdd": "adaptive, too large r_Delta_d",
          "fixed_gain_alone": "kappa = 0.99 fixed, this motor learning alone"}


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def series(rows, exp, alg, motor, field):
    sel = [r for r in rows if r["experiment"] == exp and r["algorithm"] == alg and int(r["motor"]) == motor]
    sel.sort(key=lambda r: int(r["iteration"]))
    return [int(r["iteration"]) for r in sel], [float(r[field]) if r[field] else float("nan") for r in sel]


def main(out):
    rows = read(os.path.join(out, "iterations.csv"))
    paths = read(os.path.join(out, "path.csv"))
    exps = sorted({r["experiment"] for r in rows})

    fig, axes = plt.subplots(1, len(exps), figsize=(5 * len(exps), 3.6), squeeze=False)
    for j, e in enumerate(exps):
        ax = axes[0][j]
        for m, c in zip((1, 2, 3), ("C0", "C1", "C2")):
            k, kap = series(rows, e, "adaptive", m, "kappa")
            ax.plot(k, kap, "-x", color=c, label=f"motor {m}")
            k, kap = series(rows, e, "adaptive_large_rdd", m, "kappa")
            if k:
                ax.plot(k, kap, "--", color=c, alpha=0.6, label=f"motor {m}, too large r_Dd")
        k = list(range(max(k) + 1)) if k else []
        ax.plot(k, [1.0 / (i + 1) for i in k], ":", color="k", label="1/(k+1)")
        ax.set_title(f"kappa_k, {e}")
        ax.set_xlabel("iteration k")
        ax.set_ylim(0, 1.05)
        ax.grid(True, alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig5_kappa.png"), dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(3, 2 * len(exps), figsize=(4 * 2 * len(exps), 9), squeeze=False)
    for j, e in enumerate(exps):
        for m in (1, 2, 3):
            for c, (field, name) in enumerate((("motor_inf", "|y|_inf"), ("motor_2", "|y|_2"))):
                ax = axes[m - 1][2 * j + c]
                for alg in ("adaptive", "fixed_gain", "traditional", "fixed_gain_alone"):
                    k, v = series(rows, e, alg, m, field)
                    if not k:
                        continue
                    mk, col = MARKERS[alg]
                    style = ":" if alg == "fixed_gain_alone" else "-"
                    ax.semilogy(k, v, style + mk, color=col, label=LABELS[alg], markersize=4,
                                mfc="none" if alg == "fixed_gain_alone" else col)
                ax.set_title(f"{e}, motor {m}: {name}", fontsize=9)
                ax.grid(True, which="both", alpha=0.3)
                if m == 3:
                    ax.set_xlabel("iteration k")
    axes[0][0].legend(fontsize=7)
    fig.suptitle("Motor-side error (motor rad) per iteration")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fig6_motor_error.png"), dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(4, len(exps), figsize=(6 * len(exps), 11), squeeze=False)
    for j, e in enumerate(exps):
        for m in (1, 2, 3):
            ax = axes[m - 1][j]
            for alg in ("adaptive", "fixed_gain", "traditional"):
                mk, col = MARKERS[alg]
                k, v = series(rows, e, alg, m, "motor_2")
                ax.semilogy(k, v, "-" + mk, color=col, label=f"{LABELS[alg]}: motor side", markersize=4)
                k, v = series(rows, e, alg, m, "arm_2")
                ax.semilogy(k, v, "--" + mk, color=col, alpha=0.6, label=f"{LABELS[alg]}: arm side", markersize=4)
            ax.set_title(f"{e}, motor {m}: |.|_2, motor side (solid) and arm side N(q - q_ref) (dashed)", fontsize=8)
            ax.grid(True, which="both", alpha=0.3)
        ax = axes[3][j]
        for alg in ("adaptive", "fixed_gain", "traditional"):
            mk, col = MARKERS[alg]
            sel = sorted((p for p in paths if p["experiment"] == e and p["algorithm"] == alg),
                         key=lambda p: int(p["iteration"]))
            ax.semilogy([int(p["iteration"]) for p in sel], [float(p["path_max_mm"]) for p in sel],
                        "-" + mk, color=col, label=LABELS[alg], markersize=4)
        ax.set_title(f"{e}: wrist-centre path error, max (mm)", fontsize=9)
        ax.set_xlabel("iteration k")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "arm_vs_motor.png"), dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
