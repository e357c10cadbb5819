"""bode's helpers: THD of known waveforms, the coil's voltage limit against its closed form, the
unsaturated bandwidth, and the linear models against the measured paper controllers (in test_bode_short)."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from mract.experiments.bode import thd, unsaturated_bandwidth_hz, voltage_limit_hz


def test_thd_of_a_sine_and_a_square():
    t = np.arange(0, 1.0, 1e-4)
    assert thd(t, 3.0 + np.sin(2 * np.pi * 5 * t), 5.0, 1e4) < 1e-9
    # a square wave's odd harmonics 1/k up to the 10th: sqrt(1/9 + 1/25 + 1/49 + 1/81)
    sq = np.sign(np.sin(2 * np.pi * 5 * t + 1e-3))
    assert thd(t, sq, 5.0, 1e4) == pytest.approx(math.sqrt(1 / 9 + 1 / 25 + 1 / 49 + 1 / 81), rel=0.02)
    assert thd(t, np.sin(2 * np.pi * 400 * t), 400.0, 1e3) == 0.0  # no harmonic below Nyquist


class _Map:
    def __init__(self, k):
        self.k = k

    def inverse(self, torque):
        return torque / self.k


def test_voltage_limit_matches_its_closed_form():
    k, r, l_h, v = 80.0, 3.0, 0.075, 24.0
    models = SimpleNamespace(coil_resistance_ohm=r, coil_inductance_H=l_h, supply_voltage_V=v, eddy_lag_s=0.0,
                             torque_of_current=_Map(k), gain_at=lambda t: k)
    amp, off = 2.0, 20.0
    i0, ia = off / k, amp / k
    w = math.sqrt(((v - r * i0) / ia) ** 2 - r ** 2) / l_h  # I_a |R + j w L| = V - R I_0
    assert voltage_limit_hz(models, amp, off) == pytest.approx(w / (2 * math.pi), rel=1e-6)
    # an eddy lag asks for more current at speed: a lower limit; a bigger amplitude too
    lagged = SimpleNamespace(**{**vars(models), "eddy_lag_s": 0.05})
    assert voltage_limit_hz(lagged, amp, off) < voltage_limit_hz(models, amp, off)
    assert voltage_limit_hz(models, 10.0, off) < voltage_limit_hz(models, amp, off)
    assert voltage_limit_hz(models, 1e4, off) == 0.0  # not even a slow sine fits the rail


def test_unsaturated_bandwidth():
    f = [1.0, 10.0, 20.0, 40.0, 80.0]
    flat = [0.0, -0.5, -1.0, -2.0, -2.5]
    assert unsaturated_bandwidth_hz(f, flat, [0, 0, 0, 0, 0]) == math.inf  # above f_max, never on the rail
    assert unsaturated_bandwidth_hz(f, flat, [0, 0, 0.2, 0.9, 0.9]) == 10.0
    assert unsaturated_bandwidth_hz(f, flat, [0.5, 0, 0, 0, 0]) == 0.0
    assert unsaturated_bandwidth_hz(f, [0.0, -1.0, -6.0, -9.0, -12.0], [0, 0, 0, 0.9, 0.9]) < 20.0
