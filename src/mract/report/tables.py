"""The per-paper comparison tables at the top of report.md: the paper's number, ours with the
paper's own controller (or method), ours with mract's controller (or method).

Each row names metric paths into the combined metrics.json (experiment, key, sub-keys ...); a path
whose experiment did not run or failed shows "n/a".
"""

from __future__ import annotations

# (quantity, paper's figure, path for the paper's method, path for mract's method or None)
ROWS = {
    "A": [
        ("model validation RMSE, multi-sine [N m]", "0.1635",
         ("model-validation", "rmse_multisine_Nm"), ("model-validation", "rmse_multisine_bingham_Nm")),
        ("model validation RMSE, swept-sine [N m]", "0.3527",
         ("model-validation", "rmse_sweptsine_Nm"), ("model-validation", "rmse_sweptsine_bingham_Nm")),
        *[(f"tracking RMSE, {ref}: Hall PID / load-cell PID [N m]", "config 1 ~ config 2",
           (("hall-tracking", "rmse_Nm", ref, "hall-pid"), ("hall-tracking", "rmse_Nm", ref, "sensor-pid")),
           ("hall-tracking", "rmse_Nm", ref, "mract"))
          for ref in ("square", "sine-1hz", "sine-5hz", "multisine")],
    ],
    "B": [
        ("-3 dB bandwidth [Hz]", "3.2", ("bode", "bandwidth_hz", "model-reference-ff"), ("bode", "bandwidth_hz", "mract")),
        *[(f"sine tracking RMSE at {f} Hz [N m]", paper, ("sine-tracking", "rmse_Nm", f, "model-reference-ff"),
           ("sine-tracking", "rmse_Nm", f, "mract"))
          for f, paper in (("0.5", "0.45"), ("2.5", "1.8"), ("5", "degraded"), ("10", "severe lag"))],
        ("100 s step RMSE [N m]", "0.21", ("step-100s", "rmse_Nm", "model-reference-ff"), ("step-100s", "rmse_Nm", "mract")),
        ("100 s step max abs error after settling [N m]", "< 0.5",
         ("step-100s", "max_abs_error_after_settling_Nm", "model-reference-ff"),
         ("step-100s", "max_abs_error_after_settling_Nm", "mract")),
        ("100 s step error std [N m]", "0.18", ("step-100s", "std_Nm", "model-reference-ff"), ("step-100s", "std_Nm", "mract")),
        ("GA optimum r_i [mm]", "35.7", ("design-mra", "r_i_mm"), None),
        ("GA optimum r_c [mm]", "19.5", ("design-mra", "r_c_mm"), None),
        ("GA optimum turns n", "268", ("design-mra", "turns"), None),
        ("GA optimum current I [A]", "2.0", ("design-mra", "current_A"), None),
        ("max torque [N m]", "153.7 (measured)", ("design-mra", "max_torque_Nm"), None),
    ],
    "C": [
        ("torque switch velocity [deg/s]", "6", ("torque-velocity", "switch_velocity_deg_s"), None),
        ("active / braking torque at 0.2 A [N m]", "15 / -15",
         (("torque-velocity", "torque_active_Nm"), ("torque-velocity", "torque_braking_Nm")), None),
        ("Prop. 1 bound violations (runs)", "0 (proof)", ("velocity-bound", "bound_violations"), None),
        ("invariance violations (runs)", "0 (proof)", ("velocity-bound", "invariance_violations"), None),
        ("motor limit for 10 mJ [rpm]", "50", ("safe-energy", "motor_limit_rpm"), None),
        ("peak speeds under the pushes [deg/s]", "-24, -24, +39", ("safe-energy", "peak_velocities_deg_s"), None),
        ("torque reversal after passing q_in [ms]", "immediate", ("safe-energy", "reversal_delay_ms"), None),
        ("energy above the limit without a push [s]", "0", ("safe-energy", "energy_over_limit_outside_disturbance_s"), None),
    ],
}


def _get(metrics: dict, path):
    node = metrics
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


def _cell(metrics: dict, path, fmt) -> str:
    if path is None:
        return "-"
    if isinstance(path[0], tuple):  # several values shown together
        return " / ".join(_cell(metrics, p, fmt) for p in path)
    value = _get(metrics, path)
    return "n/a" if value is None else fmt(value)


def paper_tables(metrics: dict, fmt) -> list[str]:
    """Markdown lines: one comparison table per paper."""
    lines = []
    for paper, rows in ROWS.items():
        lines += [f"**Paper {paper}**", "", "| quantity | paper | mract, paper's method | mract, mract's method |",
                  "| --- | --- | --- | --- |"]
        for quantity, paper_value, ours_paper, ours_mract in rows:
            lines.append(f"| {quantity} | {paper_value} | {_cell(metrics, ours_paper, fmt)} | "
                         f"{_cell(metrics, ours_mract, fmt)} |")
        lines.append("")
    return lines
