"""Type stubs of ilc.paper (the submodule ilc._ilc.paper): the design of Sections V-A, V-C."""

from ._ilc import KalmanOptions, LqWeights, TraditionalIlc, TransferFunction, RuleName

p0: float
zeta: float
r_delta_d: float
r_n: float
delta_g: float
filter_order: int
filter_cutoff: float
fixed_kappa: float
l_gain: float
l_shift: int
kappa_infinity_stated: float

def motor_model(motor: int) -> TransferFunction: ...
def weight_filter() -> TransferFunction: ...
def lq_weights() -> LqWeights: ...
def kalman_options(rule: RuleName = "adaptive") -> KalmanOptions: ...
def traditional_ilc(n: int) -> TraditionalIlc: ...
