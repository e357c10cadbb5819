"""`design-mra`: paper B's clutch optimization (section 2.4, Table 2) on the reference spec.

The GA maximizes the yield torque over r_i, r_c, n and I under paper B's constraints with the
magnetic circuit, the thermal circuit and the geometry of `mract.design`; the values paper B leaves
out are chosen in configs/mra-150-spec.toml. Then a multi-objective run (torque, mass, L/R) for the
Pareto plot and the FEA check of the circuit's gap field at the optimum.

Slip heat is in the constraints by default (issue 21): the duty is the spec's [duty] table (which
may state intermittent slip, `duty_cycle`), else `report.CHECK_DUTY` (slipping at 3 rpm under its
full torque, all the time). The GA above is paper B's, without slip heat, so that its optimum is the
paper's (the calibration rows); `constraints_satisfied` is that optimum's verdict *with* the duty's
slip heat, `constraints_satisfied_no_slip` its verdict under paper B's assumption, and
`with_slip_optimum` the optimum of the same GA with the slip heat in its constraints (written to
with_slip/). Writes the optimum as an actuator config (actuator.toml), metrics.json, design.json,
figures and report.md.
"""

from __future__ import annotations

from pathlib import Path

from mract.experiments.registry import register
from mract.report.metrics import write_metrics


@register("design-mra", default_config="mra-150-spec", paper="B", config_kind="design-spec",
          quick_kwargs={"pareto": False},
          summary="Paper B's constrained GA for the 150 N m-class clutch: magnetic + thermal circuits, FEA check",
          reference={"r_i_mm": "35.7", "r_c_mm": "19.5", "turns": "268", "current_A": "2.0",
                     "max_torque_Nm": "153.7 (measured)", "yoke_thickness_mm": "10.5 (rounded to 11)",
                     "B_fluid_T": "<= 1.2 (constraint)", "fluid_temp_C": "<= 130 (constraint)",
                     "slip_power_W": "neglected (no slip heat)", "fluid_temp_with_slip_C": "not considered"})
def run(config: str | Path | None, out: Path, pareto: bool = True) -> dict:
    import dataclasses

    from mract.design import problem, report, spec

    s = spec.load(config or "mra-150-spec")
    duty = s.duty if s.duty is not None else report.CHECK_DUTY
    paper = dataclasses.replace(s, duty=None)  # paper B's no-slip GA: its optimum is the paper's
    metrics = report.run_design(paper, Path(out), pareto=pareto, check_fea=True, config_name="mra-150-design")
    metrics.update(report.slip_metrics(s, _evaluation(paper, metrics)))
    with_duty = dataclasses.replace(s, duty=duty)
    hot = problem.evaluate(with_duty, metrics["r_i_mm"] / 1e3, metrics["r_c_mm"] / 1e3, int(metrics["turns"]),
                           metrics["current_A"])
    metrics["constraints_satisfied_no_slip"] = metrics["constraints_satisfied"]
    metrics["constraints_satisfied"] = bool(hot.feasible)  # the default verdict carries the slip heat
    metrics["worst_constraint_with_slip"] = max(hot.constraints.values())
    metrics["violated_with_slip"] = sorted(k for k, v in hot.constraints.items() if v > 0)
    metrics["slip_duty_cycle"] = duty.duty_cycle
    m2 = report.run_design(with_duty, Path(out) / "with_slip", pareto=False, check_fea=False, progress=False,
                           config_name="mra-150-design-with-slip")
    metrics["with_slip_optimum"] = {k: m2[k] for k in (
        "r_i_mm", "r_c_mm", "turns", "current_A", "max_torque_Nm", "max_torque_hot_Nm", "fluid_temp_C", "coil_temp_C",
        "slip_power_W", "constraints_satisfied", "worst_constraint", "mass_kg")}
    return write_metrics(Path(out), metrics)


def _evaluation(s, metrics):
    from mract.design import problem

    return problem.evaluate(s, metrics["r_i_mm"] / 1e3, metrics["r_c_mm"] / 1e3, int(metrics["turns"]),
                            metrics["current_A"])
