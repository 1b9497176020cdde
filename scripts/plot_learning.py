#!/usr/bin/env python3
"""Figures of `ilc plot` and `ilc check --plot`.

    plot_learning.py learning DATA.json OUTDIR   per axis: norms, kappa_k and p_k, errors, spectra
    plot_learning.py check DATA.json OUTDIR      per axis: |T(e^iw)| per plant, model error, band
                                                 per group: sigma_max of T(e^iw), group-NAME-check.png

DATA.json is written by the ilc tool. Curves that may lie on each other (measured and data-free
kappa_k, the two ends of the kappa range, the model and a plant) differ in line style and marker.
"""
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

STYLES = [("-", "o"), ("--", "s"), (":", "^"), ("-.", "D"), ((0, (5, 1, 1, 1)), "v"), ((0, (1, 1)), "x")]


def finite(values):
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def markevery(n):
    return max(1, n // 12)


def save(fig, outdir, name):
    path = os.path.join(outdir, name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(path)


def learning(data, outdir):
    n = data["samples"]
    dt = data["sample_time"]
    for ax in data["axes"]:
        name = ax["axis"]
        it = finite(ax["iteration"])
        fig, a = plt.subplots(figsize=(6.4, 4))
        a.semilogy(it, finite(ax["norm_2"]), "-o", label=r"$\|z_k\|_2$")
        a.semilogy(it, finite(ax["norm_inf"]), "--s", label=r"$\|z_k\|_\infty$")
        if ax["noise_floor"] is not None:
            a.axhline(ax["noise_floor"], color="k", ls=":", label=r"noise floor $\sqrt{n\,r_n}$")
        a.set_xlabel("trial k")
        a.set_ylabel("error norm")
        a.set_title(f"{name} ({ax['algorithm']}): error against trial")
        a.grid(True, which="both", alpha=0.3)
        a.legend()
        save(fig, outdir, f"{name}-norms.png")

        if ax["algorithm"] != "traditional":
            fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
            k_free = np.arange(len(ax["free_kappa"]))
            a1.plot(it, finite(ax["kappa"]), "-o", label=r"$\kappa_k$ (recorded)")
            a1.plot(k_free, finite(ax["free_kappa"]), "--x", ms=8, label=r"$\kappa_k$ data-free")
            a1.set_xlabel("trial k")
            a1.set_ylabel(r"$\kappa_k$")
            a1.grid(True, alpha=0.3)
            a1.legend()
            a2.semilogy(it, finite(ax["p"]), "-o", label=r"$p_k$ (recorded)")
            if not all(v is None for v in ax["free_p"]):
                a2.semilogy(k_free, finite(ax["free_p"]), "--x", ms=8, label=r"$p_k$ data-free")
            a2.set_xlabel("trial k")
            a2.set_ylabel(r"$p_k$")
            a2.grid(True, which="both", alpha=0.3)
            a2.legend()
            fig.suptitle(f"{name}: Kalman gain against trial")
            save(fig, outdir, f"{name}-kappa.png")

        t = np.arange(n) * (dt if dt is not None else 1.0)
        fig, a = plt.subplots(figsize=(6.4, 4))
        for i, e in enumerate(ax["errors"]):
            ls, mk = STYLES[i % len(STYLES)]
            a.plot(t, finite(e["z"]), ls=ls, marker=mk, markevery=markevery(n), label=f"trial {e['iteration']}")
        a.set_xlabel("time [s]" if dt is not None else "sample")
        a.set_ylabel(r"$z_k$")
        a.set_title(f"{name}: error of the chosen trials")
        a.grid(True, alpha=0.3)
        a.legend()
        save(fig, outdir, f"{name}-error.png")

        fig, a = plt.subplots(figsize=(6.4, 4))
        for i, e in enumerate(ax["errors"]):
            ls, mk = STYLES[i % len(STYLES)]
            z = finite(e["z"])
            spectrum = np.abs(np.fft.rfft(z)) / n
            f = np.fft.rfftfreq(n, d=dt if dt is not None else 1.0)
            a.semilogy(f[1:], np.maximum(spectrum[1:], 1e-300), ls=ls, marker=mk,
                       markevery=markevery(len(f)), label=f"trial {e['iteration']}")
        a.set_xlabel("frequency [Hz]" if dt is not None else "cycles / sample")
        a.set_ylabel(r"$|Z_k(f)|\,/\,n$")
        a.set_title(f"{name}: amplitude spectrum of the error")
        a.grid(True, which="both", alpha=0.3)
        a.legend()
        save(fig, outdir, f"{name}-spectrum.png")


FLOOR = 1e-3  # the lowest |T| a log axis of `check` draws


def check(data, outdir):
    # The axes learned alone (|T(e^iw)|), then the groups (sigma_max of the m x m T(e^iw)).
    panels = [(ax, ax["axis"], ax["algorithm"] != "traditional", False) for ax in data["axes"]]
    panels += [(g, "group-" + g["group"], g["kalman"], True) for g in data.get("groups", [])]
    for ax, name, kalman, group in panels:
        if not ax["plants"]:
            continue
        title = f"group {ax['group']} ({', '.join(ax['axes'])})" if group else name
        fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
        i = 0
        # Linear, as long as every curve stays near 1: on the model at kappa = 1, T = 0 up to
        # rounding, which a log axis blows up. A curve far above 1 (a group's corners of the
        # per-output gain box) would flatten the others on a linear axis: then a log axis, with
        # values below FLOOR drawn at FLOOR.
        largest = max(np.nanmax(finite(p[k])) for p in ax["plants"]
                      for k in ("t_kappa_max", "t_kappa_min", "t_box") if k in p)
        log = largest > 3.0
        for p in ax["plants"]:
            w = finite(p["frequency"])
            curves = [("t_kappa_max", "kappa_max"), ("t_kappa_min", "kappa_min")] if kalman else [("t_kappa_max", None)]
            if kalman and ax["kappa_min"] == ax["kappa_max"]:
                curves = curves[:1]
            if "t_box" in p:
                curves.append(("t_box", "box"))
            for key, which in curves:
                ls, mk = STYLES[i % len(STYLES)]
                i += 1
                if which == "box":
                    label = f"{p['plant']}, largest over the kappa box"
                else:
                    label = f"{p['plant']}" + (f", kappa = {ax[which]:.3g}" if which else "")
                values = np.maximum(finite(p[key]), FLOOR) if log else finite(p[key])
                a1.plot(w, values, ls=ls, marker=mk, markevery=(5 * i, 40), label=label)
        a1.axhline(1.0, color="k", lw=1.5, label="1 (monotonic below)")
        if log:
            a1.set_yscale("log")
            a1.set_ylim(bottom=FLOOR / 2)
            a1.text(0.01, 0.02, f"values below {FLOOR:g} drawn at {FLOOR:g}", transform=a1.transAxes, fontsize=7)
        else:
            a1.set_ylim(bottom=0.0)
        a1.set_ylabel(r"$\sigma_{max}(T(e^{i\omega}))$" if group else r"$|T(e^{i\omega})|$")
        a1.set_title(f"{title} ({ax['algorithm']}): trial-to-trial map")
        a1.grid(True, which="both", alpha=0.3)
        a1.legend(fontsize=7, loc="best", framealpha=0.8)
        j = 0
        for p in ax["plants"]:
            rel = finite(p["relative_error"])
            if p["plant"] == "model" or np.all(np.isnan(rel)):
                continue
            ls, mk = STYLES[j % len(STYLES)]
            j += 1
            what = "sigma(P - G) / sigma(G)" if group else "|P - G| / |G|"
            a2.semilogy(finite(p["frequency"]), np.maximum(rel, 1e-16), ls=ls, marker=mk, markevery=40,
                        label=f"{what}, {p['plant']}")
        if ax["cutoff"] is not None:
            a2.axvspan(0, ax["cutoff"], color="tab:green", alpha=0.12, label=f"filter band (cutoff {ax['cutoff']:g})")
            a1.axvline(ax["cutoff"], color="tab:green", ls="--", lw=1)
        if ax["band"] is not None:
            a2.axvline(ax["band"], color="tab:red", ls="--", label=f"identified band {ax['band']:g}")
        a2.set_xlabel(r"$\omega / \pi$ (fraction of Nyquist)")
        a2.set_ylabel("relative model error")
        a2.grid(True, which="both", alpha=0.3)
        if j or ax["cutoff"] is not None:
            a2.legend(fontsize=8)
        save(fig, outdir, f"{name}-check.png")


def main(argv):
    if len(argv) != 4 or argv[1] not in ("learning", "check"):
        print(__doc__, file=sys.stderr)
        return 2
    with open(argv[2]) as f:
        data = json.load(f)
    os.makedirs(argv[3], exist_ok=True)
    (learning if argv[1] == "learning" else check)(data, argv[3])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
