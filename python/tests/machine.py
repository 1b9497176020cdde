"""A simulated machine for the store tests and examples: the paper's model (19) with a model
error, a repeating disturbance and white measurement noise, driven through CSV files as a real
controller would be."""

import numpy as np

import ilc

PLANT = ilc.TransferFunction([0.0, 0.12], [1.0, -0.88])  # the true system; the job's model is (19)


def read_csv(path):
    with open(path) as f:
        names = f.readline().strip().split(",")
        rows = [[float(x) for x in line.split(",")] for line in f if line.strip()]
    data = np.array(rows).reshape(len(rows), len(names))
    return {name: data[:, i] for i, name in enumerate(names) if name != "time"}


def write_csv(path, columns):
    names = list(columns)
    n = len(columns[names[0]])
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for t in range(n):
            f.write(",".join(repr(float(columns[c][t])) for c in names) + "\n")


def run_trial(u, reference, seed, r_n=5e-5):
    """y = G0 (u + r) + d + noise: the measured output of one trial, per axis."""
    rng = np.random.default_rng(seed)
    y = {}
    for axis, ua in u.items():
        r = reference[axis]
        d = 0.02 * np.sin(np.arange(len(ua)) * 2 * np.pi / len(ua))
        y[axis] = PLANT.filter(ua + r) + d + rng.normal(scale=np.sqrt(r_n), size=len(ua))
    return y
