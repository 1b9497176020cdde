"""ilc: Iterative Learning Control after M. Norrlof, "An adaptive Iterative Learning Control
algorithm with experiments on an industrial robot" (2002), from Python with numpy.

The names follow the C++ library (include/ilc/*.hpp): TransferFunction, butterworth, LqWeights,
make_lq, KalmanOptions, KalmanIlc (Algorithm 1 and its fixed-gain and Kalman variants),
FullCovarianceIlc ((6a)-(6c)), TraditionalIlc ((14)), the design helpers of Section III
(p_infinity, kappa_infinity, r_delta_d_for_kappa, ...), estimate_noise_variance, simulate, and
ilc.paper (the design of Section V-C). ilc.Job reads job files with the tool's parser and
ilc.Store reads a store written by `ilc update`. InputLimits, DivergenceWatchdog and AxisLearner
are the library's front-end pieces: z = y - r, the applied input, limits and watchdog per axis.

Library errors (bad parameters, wrong lengths, NaN) raise ValueError with the library's message.
"""

from ._ilc import (  # noqa: F401  (re-exported)
    AxisLearner,
    AxisState,
    AxisUpdate,
    ClipReport,
    DivergenceWatchdog,
    InputLimits,
    WatchdogOptions,
    WatchdogState,
    WatchdogVerdict,
    FullCovarianceIlc,
    Job,
    KalmanIlc,
    KalmanOptions,
    LearningAlgorithm,
    LearningState,
    LqOperator,
    LqWeights,
    NoiseEstimate,
    SignalOperator,
    Store,
    TraditionalIlc,
    TransferFunction,
    TrialRecord,
    TrialReport,
    butterworth,
    causal_filter,
    estimate_noise_variance,
    iterations_until_kappa_below,
    kappa_infinity,
    kappa_of,
    lower_toeplitz,
    make_dense_lq,
    make_lq,
    matrix_operator,
    p_after,
    p_infinity,
    p_infinity_as_printed,
    p_next,
    paper,
    r_delta_d_for_kappa,
    shifted_matrix,
    shifted_filter,
    simulate,
    zero_phase_matrix,
    zero_phase_filter,
)

import sys as _sys

# ilc.paper lives in the extension module; make `import ilc.paper` work too.
_sys.modules[__name__ + ".paper"] = paper

__version__ = "0.1.0"

__all__ = [name for name in dir() if not name.startswith("_")]
