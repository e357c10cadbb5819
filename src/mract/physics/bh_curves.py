"""B-H curves of the clutch's magnetic materials, as dense monotone tables.

Steels use the mu_r(B) approximation of Roschke [Ro00] as implemented in the Modelica Standard
Library (Modelica.Magnetic.FluxTubes.Material.SoftMagnetic.mu_rApprox):

    mu_r(B) = 1 + (mu_i - 1 + c_a B_N) / (1 + c_b B_N + B_N^n),   B_N = |B| / B_myMax

with that library's published parameter sets:
  * pure iron "VACOFER S2 (99.95 % Fe)" (data: R. Boll, Weichmagnetische Werkstoffe, 1990):
    mu_i = 2666, B_myMax = 1.15 T, c_a = 187000, c_b = 4.24, n = 19 - paper B's rotor core and yokes;
  * electrical sheet "M350-50A": mu_i = 1210, B_myMax = 1.16 T, c_a = 24630, c_b = 2.44, n = 14 -
    paper B's silicon-steel disks.
The fit is only trusted up to B_fit (1.7 T, chosen): past its data the fit lets the polarisation
J = B - mu0 H fall, which no real material does. Above B_fit we continue with
J(H) = J_s - (J_s - J_fit) exp(-(H - H_fit) / H_c), H_c chosen so dJ/dH is continuous, and J_s the
saturation polarisation (2.15 T for iron, 2.03 T for 3 % Si steel; textbook values). So the curve is
C1, has dB/dH >= mu0 everywhere and tends to B = J_s + mu0 H.

MRF-132DG (LORD) is given by B = mu0 H + J_s tanh(mu0 (mu_i - 1) H / J_s) with mu_i = 5.0 and
J_s = 0.80 T: chosen so the curve follows LORD's published typical B-H curve of the fluid
(about 0.58 T at 100 kA/m, 0.94 T at 200 kA/m, 1.15 T at 300 kA/m) - not a fit published anywhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

MU0 = 4e-7 * math.pi
B_TABLE_MAX_T = 3.0  # tables span 0..3 T; beyond, the curve continues with slope mu0 (fully saturated)
TABLE_POINTS = 601


@dataclass(frozen=True)
class BHCurve:
    """A monotone B-H curve as a table: `b_T` strictly increasing from 0, `h_A_per_m` increasing from 0."""

    name: str
    b_T: np.ndarray
    h_A_per_m: np.ndarray
    source: str

    def h_of_b(self, b):
        """Field strength H (A/m) for flux density |B| (T); linear with slope 1/mu0 past the table."""
        b = np.abs(np.asarray(b, dtype=float))
        h = np.interp(b, self.b_T, self.h_A_per_m)
        beyond = b > self.b_T[-1]
        return np.where(beyond, self.h_A_per_m[-1] + (b - self.b_T[-1]) / MU0, h)

    def b_of_h(self, h):
        """Flux density B (T) for field strength |H| (A/m)."""
        h = np.abs(np.asarray(h, dtype=float))
        b = np.interp(h, self.h_A_per_m, self.b_T)
        beyond = h > self.h_A_per_m[-1]
        return np.where(beyond, self.b_T[-1] + (h - self.h_A_per_m[-1]) * MU0, b)

    def mu_r(self, b):
        """Secant relative permeability B / (mu0 H) at |B| (initial value at B = 0)."""
        b = np.abs(np.asarray(b, dtype=float))
        h = self.h_of_b(b)
        mu_init = self.b_T[1] / (MU0 * self.h_A_per_m[1])
        return np.where(b > 0.0, b / (MU0 * np.maximum(h, 1e-300)), mu_init)


def roschke_mu_r(b, mu_i, b_mymax, c_a, c_b, n):
    """Roschke [Ro00] / Modelica FluxTubes mu_r(B) approximation (see module docstring)."""
    bn = np.abs(b) / b_mymax
    return 1.0 + (mu_i - 1.0 + c_a * bn) / (1.0 + c_b * bn + bn**n)


def _steel_curve(name: str, params: tuple, j_sat_T: float, b_fit_T: float, source: str) -> BHCurve:
    """Roschke fit up to b_fit_T, then an exponential approach of J to j_sat_T (C1 at the join)."""
    b_lo = np.linspace(0.0, b_fit_T, 341)
    h_lo = np.zeros_like(b_lo)
    h_lo[1:] = b_lo[1:] / (MU0 * roschke_mu_r(b_lo[1:], *params))
    # slope of J = B - mu0 H at the join, from the fit (centred difference in B)
    db = 1e-4
    h_m = (b_fit_T - db) / (MU0 * roschke_mu_r(b_fit_T - db, *params))
    h_p = (b_fit_T + db) / (MU0 * roschke_mu_r(b_fit_T + db, *params))
    dj_dh = 2 * db / (h_p - h_m) - MU0
    h_fit = h_lo[-1]
    j_fit = b_fit_T - MU0 * h_fit
    h_c = (j_sat_T - j_fit) / dj_dh
    # tail sampled in H (log-spaced), then cut at the table's B range
    h_hi = h_fit + np.geomspace(1.0, 3e7, 400)
    b_hi = MU0 * h_hi + j_sat_T - (j_sat_T - j_fit) * np.exp(-(h_hi - h_fit) / h_c)
    keep = b_hi <= B_TABLE_MAX_T
    b = np.concatenate([b_lo, b_hi[keep]])
    h = np.concatenate([h_lo, h_hi[keep]])
    return BHCurve(name, b, h, source)


def _fluid_curve(mu_i: float, j_sat_T: float) -> BHCurve:
    h = np.concatenate([[0.0], np.geomspace(10.0, 2.5e6, TABLE_POINTS - 1)])
    b = MU0 * h + j_sat_T * np.tanh(MU0 * (mu_i - 1.0) * h / j_sat_T)
    return BHCurve("mrf132dg", b, h, "tanh fit chosen to follow LORD's MRF-132DG typical B-H curve")


def _linear_curve(name: str, mu_r: float) -> BHCurve:
    b = np.array([0.0, B_TABLE_MAX_T])
    return BHCurve(name, b, b / (MU0 * mu_r), f"linear, mu_r = {mu_r:g}")


VACOFER_S2 = (2666.0, 1.15, 187000.0, 4.24, 19.0)
M350_50A = (1210.0, 1.16, 24630.0, 2.44, 14.0)

PURE_IRON = _steel_curve("pure-iron", VACOFER_S2, 2.15, 1.7,
                         "Modelica FluxTubes VacoferS2 (Roschke fit of Boll 1990), J_s tail 2.15 T")
SILICON_STEEL = _steel_curve("silicon-steel", M350_50A, 2.03, 1.7,
                             "Modelica FluxTubes M350_50A (Roschke fit), J_s tail 2.03 T")
MRF132DG = _fluid_curve(mu_i=5.0, j_sat_T=0.80)
AIR = _linear_curve("air", 1.0)  # also copper, aluminium, insulation

MATERIALS: dict[str, BHCurve] = {c.name: c for c in (PURE_IRON, SILICON_STEEL, MRF132DG, AIR)}


def get(name: str) -> BHCurve:
    """A material curve by name (pure-iron, silicon-steel, mrf132dg, air); the spec loader validates names."""
    return MATERIALS[name]
