"""Example 2: reading a store written by `ilc update` and plotting its learning curves.

Without --store, first makes one as a machine would: `ilc init` with the worked example's job
(examples/tool/job.yaml: joint1 adaptive, joint2 traditional), then ten trials of the simulated
machine of example 1 with one `ilc update` between each. Then opens the store with ilc.Store
(read-only), prints its history and plots |z_k|_2, |z_k|_inf and kappa_k per axis, and the
learned input of the last trial next to the first.

Run: python3 examples/python/02_store_learning_curves.py [--store S.db] [--ilc PATH] [--out DIR] [--quick]
(the tool is found as --ilc, else $ILC_CLI, else `ilc` on PATH, else build/apps/ilc/ilc)
"""

import argparse
import os
import pathlib
import shutil
import subprocess
import tempfile

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import ilc  # noqa: E402
from plant import true_plant  # noqa: E402

HERE = pathlib.Path(__file__).resolve().parent
JOB = HERE.parent / "tool" / "job.yaml"


def find_tool(given):
    for cand in (given, os.environ.get("ILC_CLI"), shutil.which("ilc"),
                 str(HERE.parents[1] / "build" / "apps" / "ilc" / "ilc")):
        if cand and os.access(cand, os.X_OK):
            return cand
    raise SystemExit("02_store_learning_curves: the ilc tool was not found, expected --ilc PATH or $ILC_CLI")


def read_csv(path):
    with open(path) as f:
        names = f.readline().strip().split(",")
        data = np.array([[float(x) for x in line.split(",")] for line in f if line.strip()])
    return {name: data[:, i] for i, name in enumerate(names) if name != "time"}


def write_csv(path, columns):
    names = list(columns)
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for row in zip(*(columns[c] for c in names)):
            f.write(",".join(repr(float(v)) for v in row) + "\n")


def make_store(tool, work, trials=10):
    """The machine loop of the README's worked example, with the machine in Python."""
    store, u_csv, y_csv = work / "arm.db", work / "u.csv", work / "y.csv"
    subprocess.run([tool, "init", str(JOB), "--store", str(store), "--out", str(u_csv)], check=True,
                   stdout=subprocess.DEVNULL)
    job = ilc.Job.load(str(JOB))
    refs = {axis: job.reference(axis) for axis in job.axes}
    plant = true_plant()
    for k in range(trials):
        u = read_csv(u_csv)
        rng = np.random.default_rng(k)
        y = {axis: plant.filter(u[axis] + refs[axis]) + rng.normal(scale=np.sqrt(5e-5), size=job.samples)
             for axis in job.axes}
        write_csv(y_csv, y)
        subprocess.run([tool, "update", "--store", str(store), "--measured", str(y_csv), "--out", str(u_csv)],
                       check=True, stdout=subprocess.DEVNULL)
    return store


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--store", help="an existing store (default: make one in a temporary directory)")
    ap.add_argument("--ilc", help="the ilc tool, to make the store")
    ap.add_argument("--out", default=".", help="directory of the figure")
    ap.add_argument("--quick", action="store_true", help="make the store with 5 trials instead of 10")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = pathlib.Path(a.store) if a.store else make_store(find_tool(a.ilc), pathlib.Path(tmp),
                                                                 trials=5 if a.quick else 10)
        with ilc.Store(str(path)) as store:
            history = store.history()
            last = store.iterations()[-1]
            first_trial, last_trial = store.trial(0), store.trial(last)
            axes = store.axes

    print(f"{'k':>3} {'axis':8} {'kappa':>10} {'|z|_2':>10}")
    for row in history:
        kappa = "-" if row["kappa"] is None else f"{row['kappa']:.4f}"
        print(f"{row['iteration']:3d} {row['axis']:8} {kappa:>10} {row['norm_2']:10.4f}")

    fig, ax = plt.subplots(1, 4, figsize=(16, 3.8))
    for axis, marker in zip(axes, "xs"):
        rows = [r for r in history if r["axis"] == axis]
        k = [r["iteration"] for r in rows]
        ax[0].semilogy(k, [r["norm_2"] for r in rows], marker=marker, label=axis)
        ax[1].semilogy(k, [r["norm_inf"] for r in rows], marker=marker, label=axis)
        if rows[0]["kappa"] is not None:
            ax[2].plot(k, [r["kappa"] for r in rows], marker=marker, label=axis)
        ax[3].plot(last_trial[axis]["u_next"], label=f"{axis}: u_{last + 1}")
    ax[3].plot(first_trial[axes[0]]["u_next"], ":", label=f"{axes[0]}: u_1")
    ax[0].axhline(np.sqrt(5e-5 * len(first_trial[axes[0]]["measured"])), color="gray", ls=":", label="noise level")
    for x, title in zip(ax, ["|z_k|_2 (measured)", "|z_k|_inf (measured)", "kappa_k", "learned input"]):
        x.set_title(title)
        x.grid(True, which="both", alpha=0.3)
        x.legend(fontsize=8)
    for x in ax[:3]:
        x.set_xlabel("iteration k")
    ax[3].set_xlabel("sample t")
    fig.suptitle(f"store {path.name}: learning curves read with ilc.Store")
    fig.tight_layout()
    out = pathlib.Path(a.out) / "02_store_learning_curves.png"
    fig.savefig(out, dpi=90)
    print("wrote", out)


if __name__ == "__main__":
    main()
