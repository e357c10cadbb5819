"""Sensors as the controllers see them; noise comes in as pre-drawn seeded samples.

Hall sensor (paper A, TLE4990): V = g B_h + V0 + n, clipped to the ADC range and quantized to its bits,
where B_h is the field through the sensor's first-order bandwidth f_h: dB_h/dt = 2 pi f_h (B - B_h)
(f_h = 0: ideal, B_h = B; the config's default f_h = 2 kHz, datasheet-style, chosen).
Torque sensor / load cell: the transmitted torque through a first-order bandwidth, plus noise.
Encoder: absolute, 2^bits counts per turn (paper C: 17 bits), rounding to the nearest count.
Current monitor (the amplifier's current-sense output read by an ADC, the rig's only view of the coil
current): I_m = Q(i + I_off + n), n ~ N(0, sigma_I), Q a bipolar ADC of `bits` over +-range
(clipped, rounded to the nearest of 2^bits levels); bits = 0, sigma_I = I_off = 0: ideal (the
plant's current as it is). `CURRENT_MONITOR_DATASHEET` gives datasheet-style values, the config's defaults
(a Hall-effect current sensor of the ACS712/ACS723 class into a 12-bit ADC: a few mA of noise at
its bandwidth and a few mA of zero-current offset after calibration; chosen, not one part's figures).
"""

from __future__ import annotations

import math

import numpy as np

CURRENT_MONITOR_DATASHEET = {"current_noise_A": 0.003, "current_offset_A": 0.005, "current_adc_bits": 12,
                             "current_adc_range_A": 5.0}


def hall_reading(b_t: float, gain_v_per_t: float, offset_v: float, noise_v: float, bits: int, range_v: float) -> float:
    volts = min(max(gain_v_per_t * b_t + offset_v + noise_v, 0.0), range_v)
    levels = 2.0**bits - 1.0
    return math.floor(volts / range_v * levels + 0.5) * range_v / levels


def hall_to_field(volts: float, gain_v_per_t: float, offset_v: float) -> float:
    """Invert the Hall sensor's linear map (what a controller does with its reading)."""
    return (volts - offset_v) / gain_v_per_t


def encoder_reading(q_rad: float, bits: int) -> float:
    res = 2.0 * math.pi / 2.0**bits
    return math.floor(q_rad / res + 0.5) * res


def low_pass_step(filtered: float, value: float, bandwidth_hz: float, dt: float) -> float:
    """Exact step of df/dt = 2 pi f_c (value - f) with the value held over dt (0 Hz means ideal)."""
    if bandwidth_hz <= 0.0:
        return value
    return value + (filtered - value) * math.exp(-dt * 2.0 * math.pi * bandwidth_hz)


def hall_field_filter(filtered: float, b_t: float, bandwidth_hz: float, dt: float) -> float:
    """One step of the Hall sensor's bandwidth on the field it sees (0 Hz means ideal)."""
    return low_pass_step(filtered, b_t, bandwidth_hz, dt)


def torque_sensor_filter(filtered: float, torque: float, bandwidth_hz: float, dt: float) -> float:
    """One step of the sensor's first-order mechanical bandwidth (0 Hz means ideal)."""
    return low_pass_step(filtered, torque, bandwidth_hz, dt)


def current_monitor(i_a, noise_a: float, offset_a: float, bits: int, range_a: float, rng=None) -> np.ndarray:
    """The current monitor's readings of the currents i_a (module docstring); rng draws the noise."""
    i = np.asarray(i_a, float) + offset_a
    if noise_a > 0:
        i = i + (rng if rng is not None else np.random.default_rng(0)).normal(0.0, noise_a, i.shape)
    if bits > 0:
        lsb = 2.0 * range_a / (2.0**bits - 1.0)
        i = np.clip(i, -range_a, range_a)
        i = np.floor((i + range_a) / lsb + 0.5) * lsb - range_a
    return i


def monitor_is_ideal(sensors) -> bool:
    """True when the config's current monitor reads the plant's current as it is."""
    return sensors.current_noise_A == 0.0 and sensors.current_offset_A == 0.0 and sensors.current_adc_bits == 0


def apply_current_monitor(sensors, i_true, seed: int) -> np.ndarray:
    """`current_monitor` with a config's [sensors] values, its noise from its own seeded stream."""
    if monitor_is_ideal(sensors):
        return np.asarray(i_true, float)
    return current_monitor(i_true, sensors.current_noise_A, sensors.current_offset_A, sensors.current_adc_bits,
                           sensors.current_adc_range_A, np.random.default_rng([int(seed), 0x1A]))
