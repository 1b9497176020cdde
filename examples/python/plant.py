"""The simulated machine of the Python examples, as examples/example_plant.hpp builds it for the
C++ ones: the paper's model (19) times an unmodelled resonance, and a smooth reference move."""

import numpy as np

import ilc


def true_plant():
    """G0 = G R: model (19), G = 0.1 q^-1 / (1 - 0.9 q^-1), times a resonance R at 0.3 of Nyquist
    (pole radius 0.8) with unit static gain."""
    rho, theta = 0.8, 0.3 * np.pi
    a1, a2 = -2.0 * rho * np.cos(theta), rho * rho
    return ilc.paper.motor_model(1).series(ilc.TransferFunction([1.0 + a1 + a2], [1.0, a1, a2]))


def reference(n):
    """A smooth move of 1 rad and back (raised cosine over 80 % of the trial, then rest)."""
    s = np.arange(n) / (n - 1)
    return 0.5 * (1.0 - np.cos(2.0 * np.pi * np.minimum(1.0, 1.25 * s)))
