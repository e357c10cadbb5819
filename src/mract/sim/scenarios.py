"""Named bench scenarios shared by the benchmarks and the tests that check what the benchmarks time."""

from __future__ import annotations

from mract import config

# a [thermal] table of the shape `mract design` writes (conductances W/K, areas m^2, convection W/(m^2 K),
# heat capacities J/K, ambient degC, R at 20 degC ohm, temperature coefficient 1/K)
THERMAL_NETWORK = {
    "g_coil_mantle_W_per_K": 0.75, "g_coil_cap_W_per_K": 0.26, "g_cap_mantle_W_per_K": 11.1,
    "area_mantle_m2": 0.0216, "area_cap_m2": 0.0132, "convection_W_per_m2K": 6.0, "emissivity": 0.3,
    "ambient_C": 25.0, "c_coil_J_per_K": 16.6, "c_mantle_J_per_K": 60.0, "c_cap_J_per_K": 80.0,
    "resistance_20C_ohm": 10.0, "temp_coeff_per_K": 0.00393,
}


def full_joint(joint: config.Actuator) -> config.Actuator:
    """The free joint with every model on, as `realtime_factor_full` (benchmarks/sim_throughput.py) runs
    it: Bouc-Wen hysteresis, creep, a Hall sensor with 2 kHz bandwidth, noise and a 12-bit ADC, and
    THERMAL_NETWORK; values not in the joint's config are chosen, not identified."""
    data = config.to_dict(joint)
    data["field"] = {**data["field"], "hysteresis": "bouc-wen", "hysteresis_alpha": 0.98, "bw_A": 1.0,
                     "bw_beta": 5.0, "bw_gamma": 1.0, "bw_n": 1.0, "creep_fraction": 0.1,
                     "creep_time_constant_s": 10.0}
    data["sensors"] = {**data["sensors"], "hall_gain_V_per_T": 4.0, "hall_offset_V": 0.5, "hall_noise_V": 0.002,
                       "hall_adc_bits": 12, "hall_adc_range_V": 5.0, "hall_bandwidth_Hz": 2000.0}
    data["thermal"] = dict(THERMAL_NETWORK)
    return config.from_dict(data)
