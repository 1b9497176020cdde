"""ilc: Iterative Learning Control after M. Norrlof, "An adaptive Iterative Learning Control
algorithm with experiments on an industrial robot" (2002), from Python with numpy.

The names follow the C++ library (include/ilc/*.hpp): TransferFunction, butterworth, LqWeights,
make_lq, KalmanOptions, KalmanIlc (Algorithm 1 and its fixed-gain and Kalman variants),
FullCovarianceIlc ((6a)-(6c)), TraditionalIlc ((14)), the design helpers of Section III
(p_infinity, kappa_infinity, r_delta_d_for_kappa, ...), estimate_noise_variance, simulate, and
ilc.paper (the design of Section V-C).

The standard families besides the paper's (docs/algorithms.md), behind the same step contract:
NormOptimalIlc, GradientIlc (fixed step or steepest descent, on a ModelOperator), InverseIlc (on
the stable inverse, make_stable_inverse), PdIlc, ModelFreeIlc (gradient ILC with an adjoint trial
instead of a model), and the constrained ConstrainedNormOptimalIlc and ConstrainedKalmanIlc
(InputConstraints, QpOptions; the report's solver_iterations, solver_residual,
active_constraints). Their check maps: NormOptimalMap, GradientMap, InverseMap, PdMap.

The design workflow: identify_arx and model_error_model (identification), excitation (the
identification trial's input), estimate_noise_variance (r_n), and the analysis that `ilc check`
runs (summarize_model, KalmanMap / TraditionalMap, lifted_trial_map, trial_map_response,
analyse_trial_map -> MapReport).

ilc.Job reads job files with the tool's parser and ilc.Store reads a store written by
`ilc update`. InputLimits, DivergenceWatchdog and AxisLearner are the library's front-end pieces:
z = y - r, the applied input, limits and watchdog per axis; Job.learner(axis) builds the axis's
AxisLearner as `ilc update` does.

A group of coupled axes (issue 15, docs/mimo.md), on stacked signals (m n samples, channel j at
[j n, (j+1) n)): TransferMatrix (make_model_operator, channelwise), the group LQ design
(MimoLqWeights, make_mimo_lq -> MimoLqOperator), MimoKalmanIlc (MimoKalmanOptions: scalar or
per-output gain), make_norm_optimal, GroupLearner (GroupState, GroupUpdate, split/join),
identify_mimo_arx (MimoArxOrders, MimoArxResult), excitation_group, and the group's check maps
(MimoKalmanMap, MimoNormOptimalMap, MimoGradientMap, analyse_mimo_trial_map -> MimoMapReport).

Library errors (bad parameters, wrong lengths, NaN) raise ValueError with the library's message.
"""

from ._ilc import (  # noqa: F401  (re-exported)
    ArxOrders,
    ArxResult,
    AxisLearner,
    AxisState,
    AxisUpdate,
    BoxConstrainedLq,
    ClipReport,
    ConstrainedKalmanIlc,
    ConstrainedNormOptimalIlc,
    DivergenceWatchdog,
    ExcitationOptions,
    FullCovarianceIlc,
    GradientIlc,
    GradientMap,
    GradientOptions,
    GroupLearner,
    GroupState,
    GroupUpdate,
    InputConstraints,
    InputLimits,
    InverseIlc,
    InverseMap,
    InverseOperator,
    Job,
    KalmanIlc,
    KalmanMap,
    KalmanOptions,
    LearningAlgorithm,
    LearningState,
    LqOperator,
    LqWeights,
    MapReport,
    MimoArxOrders,
    MimoArxResult,
    MimoGradientMap,
    MimoKalmanIlc,
    MimoKalmanMap,
    MimoKalmanOptions,
    MimoLqOperator,
    MimoLqWeights,
    MimoMapReport,
    MimoNormOptimalMap,
    ModelErrorBound,
    ModelErrorModel,
    ModelErrorOptions,
    ModelFreeIlc,
    ModelFreeOptions,
    ModelOperator,
    ModelSummary,
    NoiseEstimate,
    NormOptimalIlc,
    NormOptimalMap,
    NormOptimalOptions,
    NormOptimalWeights,
    PdIlc,
    PdMap,
    PdOptions,
    QpOptions,
    QpSummary,
    SignalOperator,
    Store,
    TraditionalIlc,
    TraditionalMap,
    TransferFunction,
    TransferMatrix,
    TrialRecord,
    TrialReport,
    WatchdogOptions,
    WatchdogState,
    WatchdogVerdict,
    analyse_frequency,
    analyse_lifted,
    analyse_mimo_frequency,
    analyse_mimo_lifted,
    analyse_mimo_trial_map,
    analyse_trial_map,
    butterworth,
    causal_filter,
    channelwise,
    estimate_noise_variance,
    excitation,
    excitation_group,
    excitation_group_period,
    frequency_response,
    identify_arx,
    identify_mimo_arx,
    iterations_until_kappa_below,
    kappa_infinity,
    kappa_of,
    kLiftedMaxSamples,
    lifted_mimo_error_map,
    lifted_mimo_trial_map,
    lifted_trial_map,
    lower_toeplitz,
    make_dense_lq,
    make_dense_mimo_lq,
    make_lq,
    make_mimo_lq,
    make_model_operator,
    make_norm_optimal,
    make_stable_inverse,
    make_structured_mimo_lq,
    matrix_operator,
    max_in_band,
    mimo_trial_map_response,
    model_error_model,
    norm_optimal_weights,
    nrmse_fit_percent,
    p_after,
    p_infinity,
    p_infinity_as_printed,
    p_next,
    paper,
    r_delta_d_for_kappa,
    relative_error_bound,
    shifted_filter,
    shifted_matrix,
    simulate,
    summarize_model,
    trial_map_response,
    zero_phase_filter,
    zero_phase_matrix,
)

import sys as _sys

# ilc.paper lives in the extension module; make `import ilc.paper` work too.
_sys.modules[__name__ + ".paper"] = paper

__version__ = "0.1.0"

__all__ = [name for name in dir() if not name.startswith("_")]
