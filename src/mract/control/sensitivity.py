"""How much the tuned Hall loop depends on the Hall sensor's bandwidth (issue 21, a sensitivity check).

The bench identification fits the Hall sensor's own lag (`sysid.bench.identify_lags`), but a sensor of a
few kHz read at 1 kHz is below what the record resolves: the fit returns 0 and flags it not identifiable.
So the check is done on the plant: its Hall bandwidth f_h is scaled by each factor (0.5 and 1.5: the
datasheet figure +-50 %), the scaled plant is identified and tuned as `mract tune` does, and reported are

* the tuned crossover and margins on each scaled plant's identified model, and their change against the
  nominal plant's (what retuning on a rig with that sensor would give);
* the nominal gains' margins on each scaled plant's identified model (what the identification sees of it);
* the nominal gains' margins with the scaled plant's *true* sensor lag 1/(2 pi f_h) put into the loop
  model in place of the identified one (`LoopModel.hall_lag_s`): the margin the loop really has, which the
  identified model cannot show when the lag is unresolved.
"""

from __future__ import annotations

import dataclasses
import math

FACTORS = (0.5, 1.5)


def _margins(model, gains) -> dict:
    from mract.control.tuning import evaluate

    pm, gm, wc = evaluate(model, gains.kp_A_per_V, gains.ti_s, gains.hall_filter_s)
    return {"phase_margin_deg": pm, "gain_margin_db": gm if math.isfinite(gm) else None,
            "gain_margin_infinite": not math.isfinite(gm), "crossover_hz": wc / (2 * math.pi)}


def hall_bandwidth_sensitivity(act, nominal_models=None, nominal_gains=None, factors=FACTORS) -> dict:
    """The module docstring's figures for an actuator with a Hall sensor (JSON-ready: no infinities)."""
    from mract.control.tuning import loop_model, tune_mract
    from mract.sysid.bench import identify_bench

    f_h = act.sensors.hall_bandwidth_Hz
    models = nominal_models if nominal_models is not None else identify_bench(act, arx=False)
    gains = nominal_gains if nominal_gains is not None else tune_mract(models)
    t_op = 0.125 * models.torque_ceiling_Nm
    out = {"hall_bandwidth_Hz": f_h, "operating_torque_Nm": t_op,
           "nominal": {"crossover_hz": gains.crossover_hz, "phase_margin_deg": gains.phase_margin_deg,
                       "identified_hall_sensor_lag_s": models.hall_sensor_lag_s,
                       "true_hall_lag": _margins(dataclasses.replace(
                           loop_model(models, t_op), hall_lag_s=1.0 / (2 * math.pi * f_h) if f_h > 0 else 0.0), gains)}}
    for f in factors:
        scaled = act.replace(**{"sensors.hall_bandwidth_Hz": f * f_h})
        m = identify_bench(scaled, arx=False)
        g = tune_mract(m)
        lm = loop_model(m, t_op)
        true_lag = 1.0 / (2 * math.pi * f * f_h) if f_h > 0 else 0.0
        out[f"x{f:g}"] = {
            "hall_bandwidth_Hz": f * f_h, "identified_hall_sensor_lag_s": m.hall_sensor_lag_s,
            "retuned": {"crossover_hz": g.crossover_hz, "phase_margin_deg": g.phase_margin_deg,
                        "gain_margin_db": g.gain_margin_db if math.isfinite(g.gain_margin_db) else None,
                        "crossover_change": g.crossover_hz / gains.crossover_hz - 1.0,
                        "kp_change": g.kp_A_per_V / gains.kp_A_per_V - 1.0},
            "nominal_gains_identified": _margins(lm, gains),
            "nominal_gains_true_hall_lag": _margins(dataclasses.replace(lm, hall_lag_s=true_lag), gains),
        }
    return out
