"""What a design run writes: the optimum as an actuator config, metrics, figures and a short report.

The actuator config starts from the spec's base config (configs/mra-150.toml for the reference spec)
and replaces what the design decides: clutch faces/radii/gap, coil resistance/inductance/current
limit, and the field map. The simulator's field map is B = B_sat tanh(g i / B_sat) and its torque
(2/3) pi N tau_y(B) (r_o^3 - r_i^3); the design's torque comes from the circuit's radial profile.
So the config gets the *torque-equivalent* field B_eq(I) = tau_y^-1(T_design(I) / K), fitted with
(g, B_sat) by least squares over 0..I_design: then the simulated clutch's torque-current curve is the
design's (the fit error is reported). A [thermal] table carries the thermal network for the
simulator's coil-heating model; a [design] table records the design point.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from mract import config as cfg
from mract.design import fea, problem
from mract.design.optimize import OptimizationResult
from mract.design.spec import DesignSpec, Duty
from mract.errors import InputError, SolverError
from mract.physics import thermal
from mract.physics.clutch import yield_torque_coefficient
from mract.physics.fluid import field_for_yield_stress, yield_stress_mrf132dg
from mract.report import figures

MM = 1e3


def base_actuator(spec: DesignSpec) -> cfg.Actuator:
    """The spec's base actuator config; defaults (from_dict) if it does not exist yet."""
    try:
        return cfg.load(spec.base_config)
    except InputError:
        return cfg.from_dict({"name": spec.base_config})


def torque_curve(spec: DesignSpec, ev: problem.Evaluation, currents) -> np.ndarray:
    return np.array([problem.torque_at(spec, ev.geometry, float(i))[0] if i > 0 else 0.0 for i in currents])


@dataclass(frozen=True)
class FieldFit:
    gain_T_per_A: float
    saturation_T: float
    currents_A: np.ndarray
    torque_design_Nm: np.ndarray
    torque_config_Nm: np.ndarray
    max_rel_error: float  # over the upper 80 % of the current range


def fit_field(spec: DesignSpec, ev: problem.Evaluation, points: int = 25) -> FieldFit:
    g = ev.geometry
    k = yield_torque_coefficient(g.gaps, g.r_i, g.r_o)
    currents = np.linspace(0.0, ev.current_A, points)
    t_design = torque_curve(spec, ev, currents)
    tau0 = float(yield_stress_mrf132dg(0.0))
    b_eq = np.array([field_for_yield_stress(max(t / k, tau0)) for t in t_design])

    def resid(p):
        gain, sat = p
        return sat * np.tanh(gain * currents / sat) - b_eq

    slope0 = b_eq[1] / currents[1]
    sol = least_squares(resid, x0=[slope0, 1.2 * b_eq[-1]], bounds=([1e-6, 1e-3], [100.0, 3.0]))
    if not sol.success:
        raise SolverError("field-map fit (least squares)", int(sol.nfev), float(sol.cost))
    gain, sat = (float(v) for v in sol.x)
    t_cfg = k * yield_stress_mrf132dg(sat * np.tanh(gain * currents / sat))
    upper = currents >= 0.2 * ev.current_A
    err = float(np.max(np.abs(t_cfg[upper] - t_design[upper]) / t_design[upper]))
    return FieldFit(gain, sat, currents, t_design, t_cfg, err)


def actuator_config(spec: DesignSpec, ev: problem.Evaluation, fit: FieldFit, name: str | None = None) -> cfg.Actuator:
    """The optimum as an actuator config that `mract simulate` and the experiments accept."""
    base = base_actuator(spec)
    g = ev.geometry
    net = ev.network
    changes = {
        "clutch.faces": int(g.gaps),
        "clutch.r_inner_m": float(g.r_i),
        "clutch.r_outer_m": float(g.r_o),
        "clutch.gap_m": float(g.fixed.gap_m),
        "coil.resistance_ohm": float(net.resistance(net.ambient_C)),
        "coil.inductance_H": float(ev.inductance_H),
        "coil.current_limit_A": float(ev.current_A),
        "field.gain_T_per_A": fit.gain_T_per_A,
        "field.saturation_T": fit.saturation_T,
    }
    data = cfg.to_dict(base.replace(**changes))
    data["name"] = name or f"{spec.name}-optimum"
    data["description"] = (f"Optimum of design spec {spec.name} (paper B section 2.4) on base {base.name}: "
                           f"r_i {g.r_i * MM:.1f} mm, r_c {g.r_c * MM:.1f} mm, n {g.turns}, I {ev.current_A:.2f} A")
    data["thermal"] = {**net.to_table(), "coil_temp_max_C": spec.constraints.coil_temp_max_C,
                       "fluid_temp_max_C": spec.constraints.fluid_temp_max_C}
    data["design"] = {
        "spec": spec.name, "r_i_m": g.r_i, "r_c_m": g.r_c, "turns": g.turns, "current_A": ev.current_A,
        "hole_radius_m": g.r_ho, "yoke_thickness_m": g.t_y, "coil_build_m": g.build, "layers": g.layers,
        "window_height_m": g.h_c, "axial_length_m": g.h, "stator_disks": g.fixed.stator_disks,
        "rotor_disks": g.rotor_disks, "wire_diameter_m": g.fixed.wire_diameter_m,
        "max_torque_Nm": ev.torque_Nm, "i_max_A": ev.i_max_A, "mass_kg": g.mass_kg,
        "rotor_inertia_kg_m2": g.rotor_inertia_kg_m2, "field_fit_max_rel_error": fit.max_rel_error,
    }
    return cfg.from_dict(data, source="design")


def config_text(act: cfg.Actuator, spec: DesignSpec) -> str:
    header = ("# Written by `mract design` from spec " + spec.name + ". Clutch geometry, coil and field map are\n"
              "# the design's results (see [design]); every other section is the base config's, unchanged.\n"
              "# field.gain_T_per_A / saturation_T: fit of the torque-equivalent field (docs/design-tool.md).\n"
              "# coil.resistance_ohm at the ambient temperature; inductance_H = n Phi_core / I at the design current.\n")
    return header + cfg.dumps(act)


def design_metrics(res: OptimizationResult, fit: FieldFit, fea_cmp: dict | None) -> dict:
    ev, raw = res.best, res.raw
    g, c, t = ev.geometry, ev.circuit, ev.temps
    m = {
        "r_i_mm": g.r_i * MM, "r_c_mm": g.r_c * MM, "turns": g.turns, "current_A": ev.current_A,
        "max_torque_Nm": ev.torque_Nm, "max_torque_hot_Nm": ev.torque_hot_Nm,
        "B_fluid_T": c.b_max_T, "B_fluid_mean_T": c.b_mean_T, "B_core_T": c.b_core_T, "B_yoke_rc_T": c.b_yoke_rc_T,
        "coil_temp_C": t.coil_C, "fluid_temp_C": t.fluid_C, "cap_temp_C": t.cap_C, "I_max_A": ev.i_max_A,
        "coil_power_W": t.power_W, "yoke_thickness_mm": g.t_y * MM, "coil_layers": g.layers,
        "resistance_20C_ohm": g.resistance_20C_ohm, "inductance_H": ev.inductance_H,
        "time_constant_s": ev.time_constant_s, "mass_kg": g.mass_kg, "rotor_inertia_kg_m2": g.rotor_inertia_kg_m2,
        "leakage_fraction": c.leakage_fraction,
        # saturation margins: how far the fluid and core fields stay below their limits (1 = no field)
        "fluid_saturation_margin": 1.0 - c.b_max_T / res.spec.constraints.fluid_B_max_T,
        "core_saturation_margin": 1.0 - c.b_core_T / res.spec.constraints.core_B_max_T,
        "constraints_satisfied": bool(ev.feasible),
        "worst_constraint": max(ev.constraints.values()),
        "geometric_equality_residual_mm": (g.r_i - g.r_c - g.l_a) * MM,
        "rounded": res.rounded, "ga_r_i_mm": raw.r_i_m * MM, "ga_r_c_mm": raw.r_c_m * MM,
        "ga_current_A": raw.current_A, "ga_torque_Nm": raw.torque_Nm,
        "evaluations": res.evaluations, "executor": res.executor, "seed": res.spec.optimizer.seed,
        "config_field_gain_T_per_A": fit.gain_T_per_A, "config_field_saturation_T": fit.saturation_T,
        "config_torque_max_rel_error": fit.max_rel_error,
    }
    m.update(slip_metrics(res.spec, ev))
    if fea_cmp is not None:
        m.update(fea_metrics(fea_cmp))
        m["fea_inductance_H"] = fea_cmp["inductance_design_H"]
    if res.pareto:
        m["pareto_points"] = len(res.pareto)
    return m


def fea_metrics(cmp: dict) -> dict:
    """The FEA check's figures: worst relative gap-field error over every current compared (0 A to the
    top of the range, past the knee), up to the knee only, and at the design current."""
    return {"fea_max_rel_error": cmp["max_rel_error"], "fea_max_rel_error_to_knee": cmp["max_rel_error_to_knee"],
            "fea_rel_error_at_design_current": cmp["rel_error_at_design_current"], "fea_knee_current_A": cmp["knee_A"]}


CHECK_DUTY = Duty(slip_speed_rpm=3.0, torque_fraction=1.0)  # chosen: a slow slip at full torque


def slip_metrics(spec: DesignSpec, ev: problem.Evaluation) -> dict:
    """Slip heat of the design and the steady fluid temperature with and without it.

    The duty is the spec's [duty] (then the design was optimized with it), else CHECK_DUTY: what
    paper B's no-slip assumption hides when this clutch slips at 3 rpm under its full torque.
    """
    duty = spec.duty if spec.duty is not None else CHECK_DUTY
    slip = duty.slip_power_W(ev.torque_Nm)
    without = thermal.steady(ev.network, ev.current_A)
    with_slip = thermal.steady(ev.network, ev.current_A, slip)
    source = "spec [duty]" if spec.duty is not None else "check (no [duty] in the spec: designed without slip heat)"
    return {"slip_power_W": slip, "slip_speed_rpm": duty.slip_speed_rpm, "slip_torque_fraction": duty.torque_fraction,
            "slip_duty": source, "fluid_temp_no_slip_C": without.fluid_C, "fluid_temp_with_slip_C": with_slip.fluid_C,
            "coil_temp_with_slip_C": with_slip.coil_C}


# ---------------------------------------------------------------- figures


def plot_torque(fit: FieldFit, ev: problem.Evaluation, path: Path) -> None:
    fig, ax = figures.subplots(1, 1, size=(6.5, 4.0))
    a = ax[0, 0]
    a.plot(fit.currents_A, fit.torque_design_Nm, "o-", ms=3, label="design (circuit, radial profile)")
    a.plot(fit.currents_A, fit.torque_config_Nm, "--", label="written config (tanh field map)")
    a.axvline(ev.current_A, color="0.5", lw=0.8, ls=":", label=f"design current {ev.current_A:.2f} A")
    a.axhline(153.7, color="tab:red", lw=0.8, ls=":", label="paper B measured 153.7 N m")
    a.set_xlabel("coil current [A]")
    a.set_ylabel("yield torque [N m]")
    a.legend()
    figures.save(fig, path)


def plot_temperatures(spec: DesignSpec, ev: problem.Evaluation, path: Path) -> None:
    """Steady temperatures over the current range, with the design's slip heat (0 W without a [duty])."""
    currents = np.linspace(0.0, spec.variables.current_max_A, 31)
    temps = [thermal.steady(ev.network, float(i), ev.slip_power_W) for i in currents]
    fig, ax = figures.subplots(1, 1, size=(6.5, 4.0))
    a = ax[0, 0]
    a.plot(currents, [t.coil_C for t in temps], label="coil $t_0$")
    a.plot(currents, [t.fluid_C for t in temps], label="fluid / mantle $t_m$")
    a.plot(currents, [t.cap_C for t in temps], label="end caps $t_{cap}$")
    a.axhline(spec.constraints.coil_temp_max_C, color="tab:red", lw=0.8, ls="--", label="coil limit")
    a.axhline(spec.constraints.fluid_temp_max_C, color="tab:orange", lw=0.8, ls="--", label="fluid limit")
    a.axvline(ev.i_max_A, color="0.4", lw=0.8, ls=":", label=f"$I_{{max}}$ = {ev.i_max_A:.2f} A")
    a.set_ylim(spec.thermal.ambient_C - 5, min(max(t.coil_C for t in temps), 400) + 10)
    a.set_xlabel("coil current [A]")
    a.set_ylabel("steady temperature [C]")
    a.legend()
    figures.save(fig, path)


def plot_convergence(res: OptimizationResult, path: Path) -> None:
    h = np.array(res.history, dtype=float)
    fig, ax = figures.subplots(1, 2, size=(8.5, 3.5))
    ax[0, 0].plot(h[:, 0], h[:, 1], ".-")
    ax[0, 0].set_xlabel("fitness evaluations")
    ax[0, 0].set_ylabel("best feasible torque [N m]")
    ax[0, 1].plot(h[:, 0], 100 * h[:, 2], ".-")
    ax[0, 1].set_xlabel("fitness evaluations")
    ax[0, 1].set_ylabel("feasible share of population [%]")
    figures.save(fig, path)


def plot_pareto(pareto: list, path: Path) -> None:
    fig, ax = figures.subplots(1, 2, size=(9.0, 3.8))
    if pareto:
        t = np.array([e.torque_Nm for e in pareto])
        m = np.array([e.geometry.mass_kg for e in pareto])
        tc = np.array([e.time_constant_s for e in pareto]) * 1e3
        sc = ax[0, 0].scatter(m, t, c=tc, cmap="viridis", s=14)
        fig.colorbar(sc, ax=ax[0, 0], label="L/R [ms]")
        ax[0, 1].scatter(tc, t, c=m, cmap="plasma", s=14)
        ax[0, 1].set_xlabel("coil time constant L/R [ms]")
        ax[0, 1].set_ylabel("torque [N m]")
    ax[0, 0].set_xlabel("mass [kg]")
    ax[0, 0].set_ylabel("torque [N m]")
    ax[0, 0].set_title("Pareto set: torque vs mass vs L/R")
    figures.save(fig, path)


def plot_fea(cmp: dict, model: fea.MagnetostaticModel, path: Path) -> None:
    fig, ax = figures.subplots(1, 2, size=(10.0, 4.2))
    a = ax[0, 0]
    i = np.asarray(cmp["currents_A"])
    a.plot(i, cmp["b_circuit_T"], "o-", ms=3, label="magnetic circuit")
    a.plot(i, cmp["b_fea_T"], "s--", ms=3, label="axisymmetric FEA")
    a.axvline(cmp["knee_A"], color="0.5", ls=":", lw=0.8, label=f"knee {cmp['knee_A']:.2f} A")
    a.set_xlabel("coil current [A]")
    a.set_ylabel("mean gap field $\\bar B$ [T]")
    a.legend()
    b = ax[0, 1]
    mesh = model.fm.mesh
    mag = model.b_magnitude_elements(cmp["psi_design"])
    tp = b.tripcolor(mesh.p[0] * MM, mesh.p[1] * MM, mesh.t.T, facecolors=mag, cmap="inferno", shading="flat")
    fig.colorbar(tp, ax=b, label="|B| [T]")
    g = model.geometry
    b.set_xlim(0, g.r_h * MM * 1.15)
    b.set_ylim(0, (g.h_c / 2 + g.t_y) * MM * 1.6)
    b.set_aspect("equal")
    b.set_xlabel("r [mm]")
    b.set_ylabel("z [mm] (mid-plane at 0)")
    b.set_title(f"|B| at the design current {cmp['design_current_A']:.2f} A")
    figures.save(fig, path)


def knee_current(spec: DesignSpec, ev: problem.Evaluation, i_top: float) -> float:
    """Where dB/dI of the circuit's gap field falls to half its low-current value."""
    currents = np.linspace(0.0, i_top, 121)
    p = problem.circuit_params(spec, ev.geometry)
    from mract.physics import magnetics

    b = np.array([magnetics.solve(p, ev.turns, float(i)).b_mean_T for i in currents])
    slope = np.gradient(b, currents)
    below = np.flatnonzero(slope < 0.5 * slope[1])
    return float(currents[below[0]]) if below.size else float(i_top)


ABOVE_KNEE_POINTS = 3  # FEA currents from the knee to the top of the range (the knee counted once)


def fea_comparison(spec: DesignSpec, ev: problem.Evaluation, on_point=None) -> tuple[dict, fea.MagnetostaticModel]:
    """Gap field of circuit and FEA from 0 A past the knee to the top of the current range and at
    the design current; errors over all of them, up to the knee, and at the design current."""
    from mract.physics import magnetics

    i_top = max(spec.variables.current_max_A, ev.current_A)
    knee = knee_current(spec, ev, i_top)
    n = spec.fea.current_points
    currents = sorted(set(np.round(np.concatenate([np.linspace(0.0, knee, n), np.linspace(knee, i_top, ABOVE_KNEE_POINTS),
                                                   [ev.current_A]]), 6)))
    m = spec.materials
    model = fea.MagnetostaticModel(ev.geometry, core=m.core, disks=m.disks, fluid=m.fluid, size_m=spec.fea.mesh_size_m)
    p = problem.circuit_params(spec, ev.geometry)
    b_fea, b_circ, psi_design, lam_design = [], [], None, float("nan")
    for i in currents:
        r = model.solve(float(i))
        b_fea.append(r.b_gap_mean_T)
        b_circ.append(magnetics.solve(p, ev.turns, float(i)).b_mean_T)
        if abs(i - ev.current_A) < 1e-9:
            psi_design, lam_design = r.psi.copy(), r.flux_linkage_Wb
        if on_point is not None:
            on_point()
    b_fea, b_circ, cur = np.array(b_fea), np.array(b_circ), np.array(currents)
    pos = cur > 0
    rel = np.zeros_like(cur)
    rel[pos] = np.abs(b_circ[pos] - b_fea[pos]) / b_fea[pos]
    to_knee = pos & (cur <= knee + 1e-9)
    at_design = int(np.argmin(np.abs(cur - ev.current_A)))
    cmp = {
        "currents_A": cur.tolist(), "b_fea_T": b_fea.tolist(), "b_circuit_T": b_circ.tolist(), "rel_error": rel.tolist(),
        "knee_A": knee, "max_rel_error_to_knee": float(rel[to_knee].max()), "max_rel_error": float(rel[pos].max()),
        "rel_error_at_design_current": float(rel[at_design]),
        "design_current_A": ev.current_A, "inductance_design_H": lam_design / ev.current_A,
        "mesh_nodes": int(model.fm.mesh.p.shape[1]), "psi_design": psi_design,
    }
    return cmp, model


def report_text(spec: DesignSpec, metrics: dict, res: OptimizationResult) -> str:
    m = metrics
    lines = [
        f"# Clutch design: {spec.name}", "",
        "Paper B's problem (section 2.4): maximize the yield torque over r_i, r_c, n and I subject to "
        "B_fluid <= 1.2 T, core flux <= 2.2 T x core area, I <= I_max, t_m <= 130 C and the geometric relations; "
        f"pymoo mixed-variable GA, population {spec.optimizer.population}, {spec.optimizer.generations} generations, "
        f"seed {spec.optimizer.seed}, {m['evaluations']} evaluations on {m['executor']}.", "",
        "| quantity | paper B | this design |", "| --- | --- | --- |",
        f"| r_i | 35.7 mm | {m['r_i_mm']:.1f} mm |",
        f"| r_c | 19.5 mm | {m['r_c_mm']:.1f} mm |",
        f"| n | 268 | {m['turns']} |",
        f"| I | 2.0 A | {m['current_A']:.2f} A |",
        f"| yoke thickness t_y | 10.5 (11) mm | {m['yoke_thickness_mm']:.1f} mm |",
        f"| max torque | 153.7 N m (measured) | {m['max_torque_Nm']:.1f} N m (predicted) |", "",
        f"Fluid field {m['B_fluid_T']:.3f} T (max over radius; mean {m['B_fluid_mean_T']:.3f} T), core {m['B_core_T']:.3f} T, "
        f"yoke at r_c {m['B_yoke_rc_T']:.3f} T. Steady temperatures at the design current"
        f"{' and the [duty] slip heat' if spec.duty is not None else ''}: coil {m['coil_temp_C']:.1f} C, "
        f"fluid {m['fluid_temp_C']:.1f} C, caps {m['cap_temp_C']:.1f} C; I_max = {m['I_max_A']:.3f} A. "
        f"Coil {m['resistance_20C_ohm']:.2f} ohm at 20 C, L = {m['inductance_H'] * 1e3:.0f} mH, "
        f"L/R (hot) = {m['time_constant_s'] * 1e3:.0f} ms; mass {m['mass_kg']:.2f} kg. "
        f"All constraints satisfied: {m['constraints_satisfied']}.", "",
    ]
    lines += [f"Slip heat ({m['slip_duty']}): slipping at {m['slip_speed_rpm']:g} rpm under "
              f"{100 * m['slip_torque_fraction']:.0f} % of its torque the clutch puts {m['slip_power_W']:.1f} W into the "
              f"fluid; steady fluid temperature {m['fluid_temp_no_slip_C']:.1f} C without it, "
              f"{m['fluid_temp_with_slip_C']:.1f} C with it (limit {spec.constraints.fluid_temp_max_C:g} C).", ""]
    if "fea_max_rel_error" in m:
        lines += [f"FEA check: circuit vs axisymmetric FEA gap field within {100 * m['fea_max_rel_error']:.1f} % "
                  f"over 0 A to the top of the range (past the knee at {m['fea_knee_current_A']:.2f} A), "
                  f"{100 * m['fea_max_rel_error_to_knee']:.1f} % up to the knee, "
                  f"{100 * m['fea_rel_error_at_design_current']:.1f} % at the design current.", ""]
    lines += [f"The written actuator config reproduces the design's torque-current curve within "
              f"{100 * m['config_torque_max_rel_error']:.1f} % (20-100 % of the design current).", ""]
    for png in ("torque_vs_current", "temperatures_vs_current", "convergence", "pareto", "fea_check"):
        lines += [f"![{png}]({png}.png)", ""]
    return "\n".join(lines)


def write_outputs(out: Path, spec: DesignSpec, res: OptimizationResult, pareto_res: OptimizationResult | None,
                  fea_cmp: dict | None, fea_model, config_name: str | None = None) -> dict:
    """Write actuator.toml, metrics.json, design.json, the figures and report.md into `out`."""
    from mract.report.metrics import write_metrics

    out.mkdir(parents=True, exist_ok=True)
    ev = res.best
    fit = fit_field(spec, ev)
    act = actuator_config(spec, ev, fit, config_name)
    (out / "actuator.toml").write_text(config_text(act, spec))
    metrics = design_metrics(res, fit, fea_cmp)
    if pareto_res is not None:
        metrics["pareto_points"] = len(pareto_res.pareto)
    write_metrics(out, metrics)
    data = {
        "history": res.history,
        "torque_curve": {"current_A": fit.currents_A.tolist(), "design_Nm": fit.torque_design_Nm.tolist(),
                         "config_Nm": fit.torque_config_Nm.tolist()},
        "constraints": res.best.constraints,
        "pareto": [{"r_i_m": e.r_i_m, "r_c_m": e.r_c_m, "turns": e.turns, "current_A": e.current_A,
                    "torque_Nm": e.torque_Nm, "mass_kg": e.geometry.mass_kg, "time_constant_s": e.time_constant_s}
                   for e in (pareto_res.pareto if pareto_res else [])],
        "fea": {k: v for k, v in (fea_cmp or {}).items() if k != "psi_design"},
    }
    (out / "design.json").write_text(json.dumps(data, indent=1, default=float) + "\n")
    plot_torque(fit, ev, out / "torque_vs_current.png")
    plot_temperatures(spec, ev, out / "temperatures_vs_current.png")
    plot_convergence(res, out / "convergence.png")
    plot_pareto(pareto_res.pareto if pareto_res else [], out / "pareto.png")
    if fea_cmp is not None and fea_model is not None and fea_cmp["psi_design"] is not None:
        plot_fea(fea_cmp, fea_model, out / "fea_check.png")
    (out / "report.md").write_text(report_text(spec, metrics, res))
    return metrics


def run_design(spec: DesignSpec, out: Path, executor=None, pareto: bool = True, check_fea: bool = True,
               progress: bool = True, config_name: str | None = None) -> dict:
    """The whole flow: GA (paper B), optional multi-objective GA for the Pareto plot, FEA check, outputs."""
    from rich.progress import Progress

    from mract.design.distributed import InProcess
    from mract.design.optimize import optimize

    executor = executor or InProcess()
    o = spec.optimizer
    with Progress(transient=True, disable=not progress) as bar:
        task = bar.add_task(f"GA ({o.mode}) on {executor.name}", total=o.generations)
        res = optimize(spec, executor, on_generation=lambda n: bar.update(task, completed=n))
        pareto_res = res if o.mode == "multi" else None
        if pareto and pareto_res is None:
            task2 = bar.add_task("GA (torque / mass / L/R)", total=o.generations)
            pareto_res = optimize(spec.replace(**{"optimizer.mode": "multi"}), executor,
                                  on_generation=lambda n: bar.update(task2, completed=n))
        fea_cmp = fea_model = None
        if check_fea:
            task3 = bar.add_task("FEA check", total=spec.fea.current_points + 2)
            fea_cmp, fea_model = fea_comparison(spec, res.best, on_point=lambda: bar.advance(task3))
    return write_outputs(out, spec, res, pareto_res, fea_cmp, fea_model, config_name)
