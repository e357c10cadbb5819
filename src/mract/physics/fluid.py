"""MR fluid: yield stress, viscosity, temperature derating, response time.

All functions take SI units: B in tesla, stresses in pascal, temperatures in kelvin differences
or degrees Celsius where the name says so.
"""

from __future__ import annotations

import math

import numpy as np

# MRF-132DG yield stress fit (REFERENCE.md, "MR fluid data"): tau_y in kPa for B in T, valid to ~1.5 T.
MRF132DG_POLY_KPA = (52.962, -176.51, 158.79, 13.708, 0.1442)
# The quartic peaks at 1.1643 T (50.1 kPa) and dips after it; the fluid saturates instead, so the
# stress is held at the peak beyond it (monotone, as a saturating fluid is).
MRF132DG_B_MAX_T = 1.1643388566
# Paper A, eq. 4: tau_y = c * B with c = 56.135 Pa per mT of B = 56.135e3 Pa/T.
PAPER_A_C_PA_PER_T = 56.135e3


def yield_stress_mrf132dg(b_tesla):
    """Yield stress of MRF-132DG, tau_y(B) in Pa.

    tau_y[kPa] = 52.962 B^4 - 176.51 B^3 + 158.79 B^2 + 13.708 B + 0.1442 (REFERENCE.md, MRF-132DG fit).
    Uses |B| (the fluid does not care about field polarity); B is clipped at the fit's peak, 1.164 T,
    so the stress saturates at 50.1 kPa instead of following the quartic's dip past it. At B = 0 the
    fit's constant (0.14 kPa) is the off-state stress.
    """
    b = np.minimum(np.abs(b_tesla), MRF132DG_B_MAX_T)
    a4, a3, a2, a1, a0 = MRF132DG_POLY_KPA
    return 1e3 * ((((a4 * b + a3) * b + a2) * b + a1) * b + a0)


def yield_stress_linear(b_tesla, c_pa_per_t: float = PAPER_A_C_PA_PER_T):
    """Linear yield stress tau_y = c |B| (paper A eq. 4, c = 56.135 kPa/T for MRF-132DG below saturation)."""
    return c_pa_per_t * np.abs(b_tesla)


def yield_stress(b_tesla, model: str = "mrf132dg", c_pa_per_t: float = PAPER_A_C_PA_PER_T):
    """Dispatch on the fluid model name used in configs: "mrf132dg" or "linear"."""
    if model == "mrf132dg":
        return yield_stress_mrf132dg(b_tesla)
    if model == "linear":
        return yield_stress_linear(b_tesla, c_pa_per_t)
    raise ValueError(f"unknown fluid model {model!r}")


def field_for_yield_stress(tau_pa: float, model: str = "mrf132dg", c_pa_per_t: float = PAPER_A_C_PA_PER_T) -> float:
    """Inverse of `yield_stress`: the field B >= 0 in T that gives tau_pa (bisection; the fit is monotone)."""
    lo, hi = 0.0, MRF132DG_B_MAX_T if model == "mrf132dg" else max(tau_pa / c_pa_per_t * 2.0, 1.0)
    if tau_pa <= float(yield_stress(0.0, model, c_pa_per_t)):
        return 0.0
    if tau_pa > float(yield_stress(hi, model, c_pa_per_t)):
        raise ValueError(f"yield stress {tau_pa:.0f} Pa exceeds what the fluid gives at {hi} T")
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if float(yield_stress(mid, model, c_pa_per_t)) < tau_pa:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def viscosity(temp_c, eta_ref_pa_s: float = 0.092, ref_temp_c: float = 40.0, temp_coeff_per_k: float = 0.02):
    """Off-state plastic viscosity eta(T) in Pa s: eta_ref * exp(-k (T - T_ref)).

    MRF-132DG datasheet: 0.092 Pa s at 40 C (plastic viscosity, Bingham fit). The exponential
    (Andrade-type) temperature law and k = 0.02 /K are chosen (typical of hydrocarbon carriers);
    paper B eq. 2 uses eta(B) only through the viscous term, which this feeds.
    """
    return eta_ref_pa_s * np.exp(-temp_coeff_per_k * (np.asarray(temp_c) - ref_temp_c))


def yield_derating(temp_c, ref_temp_c: float = 25.0, temp_coeff_per_k: float = 0.0015):
    """Multiplicative derating of tau_y with temperature: max(0, 1 - k (T - T_ref)).

    The yield stress of MR fluids falls as the carrier thins and particles expand; a linear
    coefficient of about 0.15 %/K around room temperature is chosen here (not in papers A-C).
    Below T_ref the factor rises above 1 in the same linear way.
    """
    return np.maximum(0.0, 1.0 - temp_coeff_per_k * (np.asarray(temp_c) - ref_temp_c))


def first_order_step(x: float, target: float, tau_s: float, dt: float) -> float:
    """Exact zero-order-hold step of dx/dt = (target - x) / tau. tau <= 0 means no lag.

    Used for the fluid's own field-to-yield-stress response time (a few ms for MRF-132DG) and for
    eddy-current field lag.
    """
    if tau_s <= 0.0:
        return target
    return target + (x - target) * math.exp(-dt / tau_s)
