"""`design-mra`: paper B's clutch optimization (section 2.4, Table 2) on the reference spec.

The GA maximizes the yield torque over r_i, r_c, n and I under paper B's constraints with the
magnetic circuit, the thermal circuit and the geometry of `mract.design`; the values paper B leaves
out are chosen in configs/mra-150-spec.toml. Then a multi-objective run (torque, mass, L/R) for the
Pareto plot and the FEA check of the circuit's gap field at the optimum. The reference spec keeps
paper B's no-slip assumption; the report then shows what it hides: the slip heat of the optimum
slipping at 3 rpm under full torque and the fluid temperature with and without it. Writes the
optimum as an actuator config (actuator.toml), metrics.json, design.json, figures and report.md.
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
    from mract.design import report, spec

    s = spec.load(config or "mra-150-spec")
    metrics = report.run_design(s, Path(out), pareto=pareto, check_fea=True, config_name="mra-150-design")
    return write_metrics(Path(out), metrics)
