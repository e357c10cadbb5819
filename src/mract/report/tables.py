"""The per-paper comparison tables at the top of report.md: the paper's number, ours with the
paper's own controller (or method), ours with mract's controller (or method).

Each row names metric paths into the combined metrics.json (experiment, key, sub-keys ...); a path
whose experiment did not run or failed shows "n/a". Each row is marked *calibration* when a plant
parameter or an input was tuned so that the paper's own method lands on the paper's number (a row
whose two columns differ says so per column: "calibration (paper's method) / validation (mract)"; the
mra-150 coil, eddy lag, creep and remanence, docs/calibration.md; the GA spec's chosen values; the
field gains chosen for 153.7 N m and 15 N m; the inertia derived from paper C's 10 mJ at 6 deg/s; the
safe-energy push amplitudes), and *validation* when nothing was fitted to it: a prediction.
"""

from __future__ import annotations

CAL, VAL = "calibration", "validation"
BW_EXTRA = "time on the voltage rail up to it [-] / bandwidth over the coil's voltage limit [-]"


def _bandwidth_cell(controller: str, amplitude: str) -> tuple:
    """bode's bandwidth with its rail time and its ratio to the coil's voltage limit (`bode` docstring)."""
    return tuple(("bode", key, controller, amplitude)
                 for key in ("bandwidth_hz", "rail_fraction_at_bandwidth", "bandwidth_over_limit"))


# section titles of the reports, by an experiment's `paper`; "-" and "mract" are experiments beyond the papers
PAPER_TITLES = {"A": "Paper A - FPGA torque linearization with Hall-sensor feedback",
                "B": "Paper B - design and control of a 150 N m-class MR actuator",
                "C": "Paper C - antagonistic MR clutch pairs, bounded output",
                "-": "Beyond the papers: measured MR device data",
                "mract": "Beyond the papers: mract's own experiments"}

KIND_NOTE = ("calibration: a plant parameter or input was tuned so that the paper's method lands on this number "
             "(docs/calibration.md), so agreement there is by construction; validation: nothing was fitted to it, "
             "so the row is a prediction.")

# (quantity, paper's figure, path for the paper's method, path for mract's method or None, kind)
ROWS = {
    "A": [
        ("model validation RMSE, multi-sine [N m]", "0.1635",
         ("model-validation", "rmse_multisine_Nm"), ("model-validation", "rmse_multisine_bingham_Nm"), VAL),
        ("model validation RMSE, swept-sine [N m]", "0.3527",
         ("model-validation", "rmse_sweptsine_Nm"), ("model-validation", "rmse_sweptsine_bingham_Nm"), VAL),
        *[(f"tracking RMSE, {ref}: Hall PID / load-cell PID [N m]", "config 1 ~ config 2",
           (("hall-tracking", "rmse_Nm", ref, "hall-pid"), ("hall-tracking", "rmse_Nm", ref, "sensor-pid")),
           ("hall-tracking", "rmse_Nm", ref, "mract"), VAL)
          for ref in ("square", "sine-1hz", "sine-5hz", "multisine")],
    ],
    "B": [
        # the eddy lag and the coil were tuned so that paper B's controller lands on 3.2-3.6 Hz at 2 N m:
        # calibration for that column only; nothing was tuned to mract's figure
        (f"-3 dB bandwidth at 2 N m [Hz] / {BW_EXTRA}", "3.2 / - / -", _bandwidth_cell("model-reference-ff", "2"),
         _bandwidth_cell("mract", "2"), (CAL, VAL)),
        (f"-3 dB bandwidth at 10 N m [Hz] / {BW_EXTRA}", "- / - / -", _bandwidth_cell("model-reference-ff", "10"),
         _bandwidth_cell("mract", "10"), VAL),
        *[(f"sine tracking RMSE at {f} Hz [N m]", paper, ("sine-tracking", "rmse_Nm", f, "model-reference-ff"),
           ("sine-tracking", "rmse_Nm", f, "mract"), kind)
          for f, paper, kind in (("0.5", "0.45", CAL), ("2.5", "1.8", CAL), ("5", "degraded", VAL),
                                 ("10", "severe lag", VAL))],
        ("100 s step RMSE [N m]", "0.21", ("step-100s", "rmse_Nm", "model-reference-ff"), ("step-100s", "rmse_Nm", "mract"), CAL),
        ("100 s step max abs error after settling [N m]", "< 0.5",
         ("step-100s", "max_abs_error_after_settling_Nm", "model-reference-ff"),
         ("step-100s", "max_abs_error_after_settling_Nm", "mract"), CAL),
        ("100 s step error std [N m]", "0.18", ("step-100s", "std_Nm", "model-reference-ff"), ("step-100s", "std_Nm", "mract"), VAL),
        ("GA optimum r_i [mm]", "35.7", ("design-mra", "r_i_mm"), None, CAL),
        ("GA optimum r_c [mm]", "19.5", ("design-mra", "r_c_mm"), None, CAL),
        ("GA optimum turns n", "268", ("design-mra", "turns"), None, CAL),
        ("GA optimum current I [A]", "2.0", ("design-mra", "current_A"), None, CAL),
        ("max torque [N m]", "153.7 (measured)", ("design-mra", "max_torque_Nm"), None, CAL),
    ],
    "C": [
        ("torque switch velocity [deg/s]", "6", ("torque-velocity", "switch_velocity_deg_s"), None, VAL),
        ("active / braking torque at 0.2 A [N m]", "15 / -15",
         (("torque-velocity", "torque_active_Nm"), ("torque-velocity", "torque_braking_Nm")), None, CAL),
        ("Prop. 1 bound violations (runs)", "0 (proof)", ("velocity-bound", "bound_violations"), None, VAL),
        ("invariance violations (runs)", "0 (proof)", ("velocity-bound", "invariance_violations"), None, VAL),
        ("motor limit for 10 mJ [rpm]", "50", ("safe-energy", "motor_limit_rpm"), None, CAL),
        ("peak speeds under the pushes [deg/s]", "-24, -24, +39", ("safe-energy", "peak_velocities_deg_s"), None, CAL),
        ("torque reversal after passing q_in [ms]", "immediate", ("safe-energy", "reversal_delay_ms"), None, VAL),
        ("energy above the limit without a push [s]", "0", ("safe-energy", "energy_over_limit_outside_disturbance_s"), None, VAL),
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


def paper_rows(metrics: dict, fmt) -> dict[str, list[tuple[str, str, str, str, str]]]:
    """Per paper: (quantity, paper's figure, ours with the paper's method, ours with mract's, kind) as text."""
    return {paper: [(quantity, paper_value, _cell(metrics, ours_paper, fmt), _cell(metrics, ours_mract, fmt), kind)
                    for quantity, paper_value, ours_paper, ours_mract, kind in rows]
            for paper, rows in ROWS.items()}


def paper_tables(metrics: dict, fmt) -> list[str]:
    """Markdown lines: one comparison table per paper, each row marked calibration or validation."""
    lines = [KIND_NOTE.replace("calibration:", "*calibration*:").replace("validation:", "*validation*:"), ""]
    for paper, rows in paper_rows(metrics, fmt).items():
        lines += [f"**Paper {paper}**", "",
                  "| quantity | paper | mract, paper's method | mract, mract's method | kind |",
                  "| --- | --- | --- | --- | --- |"]
        for quantity, paper_value, ours_paper, ours_mract, kind in rows:
            kinds = f"*{kind}*" if isinstance(kind, str) else f"*{kind[0]}* (paper's method) / *{kind[1]}* (mract)"
            lines.append(f"| {quantity} | {paper_value} | {ours_paper} | {ours_mract} | {kinds} |")
        lines.append("")
    return lines
