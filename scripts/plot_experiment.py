#!/usr/bin/env python3
"""Figures of the robot experiment, drawn from its CSV files.

usage: plot_experiment.py DIR [GROUP...]   (DIR holds iterations.csv, path.csv and designs.csv;
                                            the PNGs go there; GROUP is fig5, fig6, arm or mimo,
                                            default all)

fig5_kappa.png               kappa_k per motor of the adaptive ILC (the paper's Fig. 5), one row per
                             design: measured kappa_k (solid, small filled markers), the data-free
                             Kalman sequence of the motor's design (dashed, large hollow markers),
                             kappa_inf of the design's fixed point (grey dashes), the run with a too
                             large r_Delta_d (dotted) and 1/(k+1); the motors drawn 0.15 apart in k
fig6_motor_error_DESIGN.png  |y_k|_inf and |y_k|_2 of the motor-side error per iteration for the three
                             algorithms (Fig. 6): rows motors, columns exp 1 inf, exp 1 2, exp 2 inf,
                             exp 2 2; dotted: the fixed gain with only that motor learning
arm_vs_motor_DESIGN.png      motor-side beside arm-side |.|_2 per iteration, and the wrist-centre path error
mimo_motor_error_DESIGN.png  beyond the paper (issue 15): |y_k|_2 per motor (rows) and experiment
                             (columns), decentralised adaptive and fixed-gain ILC against the same
                             designs learning the three motors jointly on the identified 3 x 3 model,
                             and both with only that motor learning (dotted)
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

MARKERS = {"adaptive": ("x", "C0"), "fixed_gain": ("o", "C1"), "traditional": ("D", "C2"),
           "adaptive_large_rdd": ("+", "C3"), "fixed_gain_alone": ("o", "C1"),
           "adaptive_alone": ("x", "C0"),
           "adaptive_mimo": ("s", "C4"), "fixed_gain_mimo": ("v", "C5")}
LABELS = {"adaptive": "adaptive", "fixed_gain": "Kalman ILC, fixed kappa",
          "traditional": "traditional (14)", "adaptive_large_rdd": "adaptive, too large r_Delta_d",
          "fixed_gain_alone": "fixed kappa, this motor learning alone",
          "adaptive_alone": "adaptive, this motor learning alone",
          "adaptive_mimo": "adaptive, 3 motors jointly (3 x 3 model)",
          "fixed_gain_mimo": "fixed kappa, 3 motors jointly (3 x 3 model)"}
MOTOR_STYLE = {1: ("C0", "o"), 2: ("C1", "s"), 3: ("C2", "^")}
DODGE = 0.15  # k offset between the motors in Fig. 5


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def series(rows, design, exp, alg, motor, field):
    sel = [r for r in rows if r["design"] == design and r["experiment"] == exp and r["algorithm"] == alg
           and int(r["motor"]) == motor]
    sel.sort(key=lambda r: int(r["iteration"]))
    return [int(r["iteration"]) for r in sel], [float(r[field]) if r[field] else float("nan") for r in sel]


def data_free(p0, r_n, r_dd, count):
    """The Kalman sequence kappa_k with r_Delta,k = r_Delta_d (no data): Section II-D."""
    out, p = [], p0
    for _ in range(count):
        out.append(p / (p + r_n))
        p = p * r_n / (p + r_n) + r_dd
    return out


def fig5(out, rows, designs, names, exps):
    """kappa_k per motor beside the data-free sequence and kappa_inf. The three motors are drawn
    DODGE apart in k (motor 1 left, motor 3 right) so that coinciding curves stay visible; the
    measured kappa_k has small filled markers, the data-free sequence large hollow ones, so a
    measured point on the data-free one shows as a filled marker inside a hollow one."""
    fig, axes = plt.subplots(len(names), len(exps), figsize=(5.5 * len(exps), 3.6 * len(names) + 1.0),
                             squeeze=False)
    handles = {}
    for i, d in enumerate(names):
        for j, e in enumerate(exps):
            ax = axes[i][j]
            kmax = 0
            kinf = {}
            for m in (1, 2, 3):
                col, mk = MOTOR_STYLE[m]
                dx = DODGE * (m - 2)
                k, kap = series(rows, d, e, "adaptive", m, "kappa")
                if not k:
                    continue
                kmax = max(kmax, max(k))
                h, = ax.plot([x + dx for x in k], kap, "-" + mk, color=col, markersize=4, lw=1.5)
                handles.setdefault(f"motor {m}: measured kappa_k", h)
                ds = designs.get((d, e, m))
                if ds:
                    free = data_free(float(ds["p0"]), float(ds["r_n"]), float(ds["r_delta_d"]), len(k))
                    h, = ax.plot([x + dx for x in k], free, "--" + mk, color=col, mfc="none", markersize=9,
                                 lw=1.0, alpha=0.9)
                    handles.setdefault(f"motor {m}: data-free Kalman sequence", h)
                    kinf.setdefault(round(float(ds["kappa_inf"]), 4), []).append(m)
                k, kap = series(rows, d, e, "adaptive_large_rdd", m, "kappa")
                if k:
                    h, = ax.plot([x + dx for x in k], kap, ":", color=col, lw=1.2, alpha=0.7)
                    handles.setdefault(f"motor {m}: too large r_Delta_d", h)
            for value in kinf:
                h = ax.axhline(value, color="0.35", ls=(0, (6, 3)), lw=0.9)
                handles.setdefault("kappa_inf of the design (fixed point)", h)
            ks = list(range(kmax + 1))
            h, = ax.plot(ks, [1.0 / (x + 1) for x in ks], "-.", color="k", lw=0.8)
            handles.setdefault("1/(k+1)", h)
            values = ", ".join(f"{v:.3f}" for v in sorted(kinf))
            ax.set_title(f"kappa_k, {e}, {d} design (kappa_inf = {values})", fontsize=10)
            ax.set_xlabel(f"iteration k (motors drawn {DODGE} apart)", fontsize=8)
            ax.set_ylim(0, 1.05)
            ax.grid(True, alpha=0.3)
    fig.legend(list(handles.values()), list(handles.keys()), loc="lower center", ncol=4, fontsize=7)
    fig.tight_layout(rect=(0, 0.8 / (3.6 * len(names) + 1.0), 1, 1))
    fig.savefig(os.path.join(out, "fig5_kappa.png"), dpi=110)
    plt.close(fig)


def fig6(out, rows, d, exps):
    fig, axes = plt.subplots(3, 2 * len(exps), figsize=(4 * 2 * len(exps), 9), squeeze=False)
    for j, e in enumerate(exps):
        for m in (1, 2, 3):
            for c, (field, name) in enumerate((("motor_inf", "|y|_inf"), ("motor_2", "|y|_2"))):
                ax = axes[m - 1][2 * j + c]
                for alg in ("adaptive", "fixed_gain", "traditional", "fixed_gain_alone"):
                    k, v = series(rows, d, e, alg, m, field)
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
    fig.suptitle(f"Motor-side error (motor rad) per iteration, {d} design")
    fig.tight_layout()
    fig.savefig(os.path.join(out, f"fig6_motor_error_{d}.png"), dpi=100)
    plt.close(fig)


def arm(out, rows, paths, d, exps):
    fig, axes = plt.subplots(4, len(exps), figsize=(6 * len(exps), 11), squeeze=False)
    for j, e in enumerate(exps):
        for m in (1, 2, 3):
            ax = axes[m - 1][j]
            for alg in ("adaptive", "fixed_gain", "traditional"):
                mk, col = MARKERS[alg]
                k, v = series(rows, d, e, alg, m, "motor_2")
                if not k:
                    continue
                ax.semilogy(k, v, "-" + mk, color=col, label=f"{LABELS[alg]}: motor side", markersize=4)
                k, v = series(rows, d, e, alg, m, "arm_2")
                ax.semilogy(k, v, "--" + mk, color=col, alpha=0.6, label=f"{LABELS[alg]}: arm side", markersize=4)
            ax.set_title(f"{e}, motor {m}: |.|_2, motor side (solid) and arm side N(q - q_ref) (dashed)", fontsize=8)
            ax.grid(True, which="both", alpha=0.3)
        ax = axes[3][j]
        for alg in ("adaptive", "fixed_gain", "traditional"):
            mk, col = MARKERS[alg]
            sel = sorted((p for p in paths if p["design"] == d and p["experiment"] == e and p["algorithm"] == alg),
                         key=lambda p: int(p["iteration"]))
            if sel:
                ax.semilogy([int(p["iteration"]) for p in sel], [float(p["path_max_mm"]) for p in sel],
                            "-" + mk, color=col, label=LABELS[alg], markersize=4)
        ax.set_title(f"{e}: wrist-centre path error, max (mm), {d} design", fontsize=9)
        ax.set_xlabel("iteration k")
        ax.grid(True, which="both", alpha=0.3)
    axes[0][0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(os.path.join(out, f"arm_vs_motor_{d}.png"), dpi=90)
    plt.close(fig)


def mimo(out, rows, d, exps):
    """|y_k|_2 per motor: decentralised against joint (MIMO) learning, beyond the paper."""
    algs = ("adaptive", "adaptive_mimo", "adaptive_alone", "fixed_gain", "fixed_gain_mimo",
            "fixed_gain_alone")
    if not any(r["algorithm"] in ("adaptive_mimo", "fixed_gain_mimo") and r["design"] == d for r in rows):
        return
    fig, axes = plt.subplots(3, len(exps), figsize=(5.5 * len(exps), 9), squeeze=False)
    for j, e in enumerate(exps):
        for m in (1, 2, 3):
            ax = axes[m - 1][j]
            for alg in algs:
                k, v = series(rows, d, e, alg, m, "motor_2")
                if not k:
                    continue
                mk, col = MARKERS[alg]
                alone = alg.endswith("_alone")
                style = ":" if alone else "--" if alg.endswith("_mimo") else "-"
                ax.semilogy(k, v, style + mk, color=col, label=LABELS[alg], markersize=4,
                            mfc="none" if alone else col)
            ax.set_title(f"{e}, motor {m}: |y|_2", fontsize=9)
            ax.grid(True, which="both", alpha=0.3)
            if m == 3:
                ax.set_xlabel("iteration k")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(f"Decentralised against joint (3 x 3) learning, {d} design: beyond the paper")
    fig.tight_layout()
    fig.savefig(os.path.join(out, f"mimo_motor_error_{d}.png"), dpi=100)
    plt.close(fig)


def main(out, groups):
    rows = read(os.path.join(out, "iterations.csv"))
    paths = read(os.path.join(out, "path.csv"))
    designs = {(r["design"], r["experiment"], int(r["motor"])): r for r in read(os.path.join(out, "designs.csv"))}
    names = []
    for r in rows:
        if r["design"] not in names:
            names.append(r["design"])
    exps = sorted({r["experiment"] for r in rows})
    if "fig5" in groups:
        fig5(out, rows, designs, names, exps)
    for d in names:
        if "fig6" in groups:
            fig6(out, rows, d, exps)
        if "arm" in groups:
            arm(out, rows, paths, d, exps)
        if "mimo" in groups:
            mimo(out, rows, d, exps)


if __name__ == "__main__":
    if len(sys.argv) < 2 or any(g not in ("fig5", "fig6", "arm", "mimo") for g in sys.argv[2:]):
        sys.exit(__doc__)
    main(sys.argv[1], set(sys.argv[2:]) or {"fig5", "fig6", "arm", "mimo"})
