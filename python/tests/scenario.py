"""The signals of the bit-for-bit scenario, built exactly as python/tests/reference.cpp builds
them (integers and powers of two, so that both sides hold the same doubles)."""

import numpy as np

N = 40
STEPS = 5
APPLIED_STEP = 2


def signal(n, k):
    t = np.arange(n)
    return ((t * 37 + 13 * k + 11) % 101 - 50) / 64.0 / float(1 << k)


def perturbation(n, k):
    t = np.arange(n)
    return ((t * 5 + k) % 7 - 3) / 256.0
