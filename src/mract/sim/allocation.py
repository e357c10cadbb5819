"""Antagonistic allocation: one signed torque command -> the two clutch currents (paper C eq. 3)."""

from __future__ import annotations

from numba import njit


@njit(cache=True, error_model="numpy", inline="always")
def allocate_antagonistic(torque, torque_per_a, bias_a, deadband_nm, i_max):
    """Split a signed torque over the CCW (+) and CW (-) clutch currents; returns (i_pos, i_neg).

    Inside the deadband both clutches hold the bias current, whose torques cancel while both are
    active (paper C Fig. 4c); outside it the clutch in the torque's direction carries
    bias + (|T| - deadband) / k_T, clipped at i_max, and the other stays at the bias. A small bias
    keeps both fluids magnetized, which shortens the response when the sign of the command flips
    (remanence then works for the command instead of against it).
    """
    mag = abs(torque)
    extra = 0.0 if mag <= deadband_nm else (mag - deadband_nm) / torque_per_a
    drive = min(bias_a + extra, i_max)
    if torque >= 0.0:
        return drive, bias_a
    return bias_a, drive
