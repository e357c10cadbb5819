"""Verdicts on closed-loop runs that look at more than one number: the stability verdict of
`robustness` (rail time, spectral lines, torque std) and the spectral helpers `bode` shares.

Stable (issue 21), over a measuring window of a constant-demand run:

* the coil voltage sits on its supply rail less than `RAIL_FRACTION_MAX` (1 %) of the window
  (`mract.control.torque.saturated_fractions`): a loop that chatters on the rail is not stable
  even when the torque sensor's low-pass hides it;
* no spectral line of the torque-sensor reading stands more than `LINE_DB_MAX` (10 dB) over the
  noise floor (`spectral_line_db`): a limit cycle is a line, sensor and loop noise are not;
* the torque-sensor std is below `STD_FACTOR` (3) times the sensor's noise.
"""

from __future__ import annotations

import math

import numpy as np

RAIL_FRACTION_MAX = 0.01
LINE_DB_MAX = 10.0
STD_FACTOR = 3.0
WELCH_SEGMENTS = 4  # chosen: Welch averages of a 1 s window at 4 Hz resolution (chi^2 with 8 dof per bin)
FLOOR_HALF_WIDTH = 8  # chosen: the noise floor is the running median over +-8 bins (+-32 Hz at 4 Hz)


def spectral_line_db(y, fs_hz: float, segments: int = WELCH_SEGMENTS,
                     half_width: int = FLOOR_HALF_WIDTH) -> tuple[float, float]:
    """(level dB, frequency Hz) of the strongest spectral line of y over its noise floor.

    Welch's estimate (Hann window, segments of len(y)/`segments` samples overlapping by half,
    linear detrend; Welch 1967) without its DC bin; the floor at bin k is the median of the bins
    k - half_width .. k + half_width (truncated at the ends). A line (a sine: the Hann main lobe,
    3 bins) does not move that median and stands out of it; a broad noise hump (white sensor noise,
    the loop's noise shaping) moves it and does not. For white noise (7 half-overlapping segments, about
    11 degrees of freedom a bin) the largest of ~125 bins over its median is about 4-5 dB, well
    under 10 dB (`tests/experiments/test_verdicts.py`).
    """
    from scipy.signal import welch

    y = np.asarray(y, float)
    if y.size < 32 or not np.all(np.isfinite(y)):
        return (math.inf if y.size >= 32 else 0.0), math.nan
    f, p = welch(y, fs=fs_hz, nperseg=max(16, y.size // segments), detrend="linear")
    f, p = f[1:], p[1:]
    if not np.any(p > 0):
        return 0.0, math.nan
    n = p.size
    floor = np.array([np.median(p[max(0, k - half_width):min(n, k + half_width + 1)]) for k in range(n)])
    floor = np.maximum(floor, np.max(p) * 1e-15)
    ratio = p / floor
    k = int(np.argmax(ratio))
    return float(10.0 * math.log10(ratio[k])), float(f[k])


def stability_verdict(rail_fraction: float, line_db: float, torque_std_Nm: float, torque_noise_Nm: float) -> dict:
    """The three tests of the module docstring, each by name, and `stable` = all three."""
    tests = {"rail_ok": bool(rail_fraction < RAIL_FRACTION_MAX), "line_ok": bool(line_db <= LINE_DB_MAX),
             "std_ok": bool(torque_std_Nm < STD_FACTOR * torque_noise_Nm)}
    return {**tests, "stable": all(tests.values())}
