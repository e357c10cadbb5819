"""Throughput of the virtual bench: full models, and a fair solve_ivp peer.

Reduced scenario (`realtime_factor`): the antagonistic joint (configs/antagonistic-joint.toml) for 10 s,
10 kHz plant, 1 kHz compiled PI velocity controller with antagonistic allocation, reciprocating at
+-3.5 deg/s with an external push past the input speed (active, stuck and braking phases); no
hysteresis, ideal sensors.

Full models (`realtime_factor_full`): the same free joint and push (stick-slip: active, stuck and
braking phases) with every model on: Bouc-Wen hysteresis, eddy lag, creep, the fluid lag, thermal
tracking (a [thermal] network of the shape `mract design` writes: coil heating, slip heat into the
fluid, the fluid's derating and the coil's R(T), updated every 0.1 s, compiled into the kernel call:
`kernels.run_ticks_thermal`), a Hall sensor with 2 kHz bandwidth, noise and ADC, the 17-bit encoder;
one core (the process is pinned to one CPU where the OS allows). Target: >= 1,000. Beside it,
`realtime_factor_full_thermal_in_python`: the same runs with the thermal update in Python between
kernel chunks (`simulate(..., thermal_kernel=False)`, the path before 18 Dec 2026, bit for bit the
same results). The locked benches `dasa-hall` and `mra-150` under the compiled torque
PI (`realtime_factor_full_locked`, `realtime_factor_full_bouc_wen`: the slower of the two, no
thermal), `mra-150` with a 16-cell Preisach model (`realtime_factor_preisach`), and
`profile_mra150_ns_per_step` (one part removed at a time: where the time goes) as before.

Peer: the reduced scenario for `scipy.integrate.solve_ivp` (RK45) as a careful user would write it:
a scalar right-hand side (floats and `math`, no arrays) with the same states (per clutch: amplifier
integrator, coil current, field after the eddy lag, yield stress after the fluid lag; joint angle and
speed), restarted at each 1 kHz controller tick (ZOH) and at slip/break-loose events. mract and the
peer are timed interleaved (repeat i: mract, then the peer at every tolerance), warm, over the full
duration, with the same repeat count and the same statistic (the median). Trajectories are compared
over the whole run at the controller ticks, at rtol 1e-6, 1e-4, 1e-3 and 1e-2: the difference is a
model difference (the peer's amplifier and lags are continuous; the kernel holds its inputs over each
0.1 ms plant step) that does not shrink with the tolerance, so the headline `speedup_vs_solve_ivp` is
taken at the loosest tolerance whose max |q' - q'_peer| stays within 10 % of the one at 1e-6
(`speedup_rtol` says which; `speedup_vs_solve_ivp_by_rtol` has them all). That model difference is
removed by raising the kernel's plant rate: the difference must shrink with the step
(`trajectory_diff_by_plant_rate_Hz`).

JIT compilation is excluded by warm-up runs. Prints a summary, then JSON last.
Usage: python benchmarks/sim_throughput.py [--duration 10] [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np
from scipy.integrate import solve_ivp

from mract import config
from mract.control.controllers import antagonistic_velocity, torque_pi
from mract.physics.fluid import MRF132DG_B_MAX_T, MRF132DG_POLY_KPA
from mract.sim.allocation import allocate_antagonistic
from mract.sim.loop import RPM, simulate
from mract.sim.plant import static_torque, viscous_coefficient, yield_coefficient
from mract.sim.scenarios import full_joint

DEG = math.pi / 180.0


def reference(t):
    return np.where(np.floor(np.asarray(t) / 2.5) % 2 == 0, 1.0, -1.0) * 3.5 * DEG


def push_scalar(t: float) -> float:
    """An 18 N m half-sine push from 0.8 s to 1.8 s (past the 6 deg/s input speed)."""
    return -18.0 * math.sin(math.pi * (t - 0.8)) if 0.8 < t < 1.8 else 0.0


def push(t):
    t = np.asarray(t, dtype=float)
    out = np.zeros_like(t)
    inside = (t > 0.8) & (t < 1.8)
    out[inside] = -18.0 * np.sin(math.pi * (t[inside] - 0.8))
    return out


def run_mract(act, duration, log_every=None, thermal_kernel=True):
    ctrl = antagonistic_velocity(rate_hz=act.control.rate_Hz, motor_rpm=act.motor.speed_rpm, reference=reference)
    return simulate(act, duration, controller=ctrl, t_ext=push, log_every=log_every, thermal_kernel=thermal_kernel)


def torque_reference(t):
    """Torque demand of the full-model runs: steps and a 5 Hz sine over a quarter of full scale."""
    t = np.asarray(t, dtype=float)
    return 0.25 + 0.15 * np.sign(np.sin(2 * math.pi * 0.5 * t)) + 0.05 * np.sin(2 * math.pi * 5 * t)


def run_full(act, duration):
    """The bench under the compiled torque PI (gains set from the static map, nothing tuned)."""
    full = float(static_torque(act, act.coil.current_limit_A))
    ref = lambda t: torque_reference(t) * full
    ctrl = torque_pi(rate_hz=act.control.rate_Hz, motor_rpm=act.motor.speed_rpm, reference=ref,
                     kp_a_per_nm=0.2 / full * act.coil.current_limit_A, ki_a_per_nm_s=5.0 / full * act.coil.current_limit_A,
                     ff_a_per_nm=act.coil.current_limit_A / full, i_max_a=act.coil.current_limit_A)
    return simulate(act, duration, controller=ctrl)


def timed(fn, repeat, cpus=None):
    """Run fn `repeat` times: its last result and the wall times (CPU times appended to `cpus`)."""
    walls = []
    out = None
    for _ in range(repeat):
        start, c0 = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - start)
        if cpus is not None:
            cpus.append(time.process_time() - c0)
    return out, walls


class SolveIvpPlant:
    """The antagonistic joint as a user would write it for solve_ivp: scalar RHS, modes switched by events."""

    def __init__(self, act):
        c, f, fl, m = act.coil, act.field, act.fluid, act.mechanics
        self.wc = 2 * math.pi * c.amplifier_bandwidth_Hz
        self.kp, self.ki = self.wc * c.inductance_H, self.wc * c.resistance_ohm
        self.r, self.l, self.vmax, self.ilim = c.resistance_ohm, c.inductance_H, c.supply_voltage_V, c.current_limit_A
        self.bsat, self.gain = f.saturation_T, f.gain_T_per_A
        self.tau_eddy, self.tau_fluid = f.eddy_time_constant_s, fl.response_time_s
        self.k_yield = yield_coefficient(act)
        self.drag = act.clutch.drag_torque_Nm
        self.k_b = viscous_coefficient(act)
        self.j, self.kd = m.inertia_kg_m2, m.damping_Nm_s_per_rad
        self.qin = act.motor.beta * act.motor.speed_rpm * RPM

    @staticmethod
    def tau_y(b: float) -> float:
        a4, a3, a2, a1, a0 = MRF132DG_POLY_KPA
        b = min(abs(b), MRF132DG_B_MAX_T)
        return 1e3 * ((((a4 * b + a3) * b + a2) * b + a1) * b + a0)

    def clutch_rhs(self, integ, i, b, tau, i_cmd):
        """d/dt of (integrator, current, B, tau) of one clutch, and its T_m."""
        err = min(max(i_cmd, -self.ilim), self.ilim) - i
        v = self.kp * err + integ
        d_integ = self.ki * err
        if v > self.vmax:
            v, d_integ = self.vmax, 0.0
        elif v < -self.vmax:
            v, d_integ = -self.vmax, 0.0
        b_static = self.bsat * math.tanh(self.gain * i / self.bsat)
        return (d_integ, (v - self.r * i) / self.l, (b_static - b) / self.tau_eddy,
                (self.tau_y(b) - tau) / self.tau_fluid, self.k_yield * tau + self.drag)

    def rhs(self, t, x, i0, i1, m0, m1, stuck_speed):
        a = self.clutch_rhs(x[0], x[1], x[2], x[3], i0)
        c = self.clutch_rhs(x[4], x[5], x[6], x[7], i1)
        v = x[9]
        if stuck_speed is not None:
            return [a[0], a[1], a[2], a[3], c[0], c[1], c[2], c[3], stuck_speed, 0.0]
        torque = push_scalar(t) + m0 * a[4] + self.k_b * (self.qin - v) + m1 * c[4] + self.k_b * (-self.qin - v)
        return [a[0], a[1], a[2], a[3], c[0], c[1], c[2], c[3], v, (torque - self.kd * v) / self.j]

    def stuck_demand(self, t, x, i0, i1, k):
        """Torque the stuck clutch k must give to hold q'' = 0, and its capacity."""
        tm = (self.k_yield * x[3] + self.drag, self.k_yield * x[7] + self.drag)
        v = x[9]
        o = 1 - k
        slip_o = (self.qin if o == 0 else -self.qin) - v
        t_other = math.copysign(tm[o], slip_o) + self.k_b * slip_o
        return self.kd * v - push_scalar(t) - t_other, tm[k]


def run_solve_ivp(act, duration, rtol):
    """The peer over `duration`; returns (q, qd) at every controller tick and the number of solves."""
    plant = SolveIvpPlant(act)
    dt_c = 1.0 / act.control.rate_Hz
    x = np.zeros(10)
    x[3] = x[7] = plant.tau_y(0.0)
    q_prev, vel, integ = 0.0, 0.0, 0.0
    res_q = 2 * math.pi / 2**act.sensors.encoder_bits
    stuck = None  # index of the stuck clutch, if any
    skip = None  # clutch whose event just fired: its surface is where the next solve starts
    modes = [1.0, -1.0]
    n_ticks = int(round(duration / dt_c))
    traj = np.zeros((n_ticks, 2))
    solves = 0
    qin = plant.qin
    atol = rtol * 1e-3

    def cross0(tt, xx, *_):
        return xx[9] - qin

    def cross1(tt, xx, *_):
        return xx[9] + qin

    cross0.terminal = cross1.terminal = True
    for tick in range(n_ticks):
        t0 = tick * dt_c
        traj[tick] = x[8], x[9]
        # the compiled controller's PI + allocation, in Python
        q_meas = math.floor(x[8] / res_q + 0.5) * res_q
        raw = (q_meas - q_prev) / dt_c if tick else 0.0
        q_prev = q_meas
        vel += dt_c / (0.01 + dt_c) * (raw - vel)
        err = float(reference(t0)) - vel
        integ = min(max(integ + 300.0 * err * dt_c, -15.0), 15.0)
        i0, i1 = allocate_antagonistic(60.0 * err + integ, 75.0, 0.01, 0.0, 0.2)
        t, t_end = t0, t0 + dt_c
        while t < t_end - 1e-12:
            if stuck is not None:
                speed = qin if stuck == 0 else -qin

                def breakaway(tt, xx, *_, k=stuck):
                    demand, cap = plant.stuck_demand(tt, xx, i0, i1, k)
                    return cap - abs(demand)

                breakaway.terminal = True
                sol = solve_ivp(plant.rhs, (t, t_end), x, args=(i0, i1, modes[0], modes[1], speed), events=breakaway,
                                max_step=dt_c, rtol=rtol, atol=atol)
                solves += 1
                x, t = sol.y[:, -1].copy(), sol.t[-1]
                x[9] = speed
                if sol.status == 1:
                    demand, _ = plant.stuck_demand(t, x, i0, i1, stuck)
                    modes[stuck] = 1.0 if demand > 0 else -1.0
                    skip, stuck = stuck, None
            else:
                watched = [(k, ev) for k, ev in ((0, cross0), (1, cross1)) if k != skip]
                sol = solve_ivp(plant.rhs, (t, t_end), x, args=(i0, i1, modes[0], modes[1], None),
                                events=[ev for _, ev in watched], max_step=dt_c, rtol=rtol, atol=atol)
                solves += 1
                x, t = sol.y[:, -1].copy(), sol.t[-1]
                skip = None
                if sol.status == 1:
                    k = next(k for (k, _), te in zip(watched, sol.t_events) if te.size)
                    x[9] = qin if k == 0 else -qin
                    demand, cap = plant.stuck_demand(t, x, i0, i1, k)
                    if abs(demand) <= cap:
                        stuck = k
                    else:
                        modes[k] = 1.0 if demand > 0 else -1.0
                        skip = k  # it passes through: do not re-detect the surface it starts on
    return traj, solves


def trajectory_diff(res, traj):
    """max |q - q_peer| and max |q' - q'_peer| over the run, at the controller ticks (res: log_every=1)."""
    m = round(res.dt_ctrl / res.dt)
    # log row i is the state after plant step i + 1; tick n starts after n * m steps
    q = np.concatenate([[0.0], res.log["q_rad"][m - 1::m][:-1]])
    qd = np.concatenate([[0.0], res.log["qd_rad_s"][m - 1::m][:-1]])
    return float(np.max(np.abs(q - traj[:, 0]))), float(np.max(np.abs(qd - traj[:, 1])))


def realtime(fn, act, duration, repeat):
    fn(act, min(duration, 0.5))  # JIT compilation and first touch of memory, excluded
    cpus = []
    _, walls = timed(lambda: fn(act, duration), repeat, cpus)
    # CPU time beside wall time: on a shared machine the wall clock also counts waiting for a core
    steps = duration * act.sim.plant_rate_Hz
    return {"best": duration / min(walls), "median": duration / float(np.median(walls)),
            "median_cpu": duration / float(np.median(cpus)),
            "ns_per_plant_step": float(np.median(walls)) / steps * 1e9,
            "ns_per_plant_step_cpu": float(np.median(cpus)) / steps * 1e9}


def pin_one_core() -> bool:
    """Run on one CPU (Linux sched_setaffinity); False where the OS does not allow it."""
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        return True
    except (AttributeError, OSError):
        return False


PEER_RTOLS = (1e-6, 1e-4, 1e-3, 1e-2)
AGREEMENT_SLACK = 1.1  # the agreement is kept while max |q' - q'_peer| <= 1.1 x its value at rtol 1e-6


def peer_comparison(joint, duration, repeat):
    """mract and the peer at every rtol, interleaved, medians of `repeat`; the headline speed-up at the
    loosest rtol that keeps the agreement."""
    run_mract(joint, min(duration, 0.5))  # JIT, excluded
    for rtol in PEER_RTOLS:
        run_solve_ivp(joint, 0.2, rtol)  # warm: imports, first calls
    walls = {"mract": []} | {rtol: [] for rtol in PEER_RTOLS}
    trajs, solves = {}, {}
    for _ in range(repeat):
        start = time.perf_counter()
        run_mract(joint, duration)
        walls["mract"].append(time.perf_counter() - start)
        for rtol in PEER_RTOLS:
            start = time.perf_counter()
            trajs[rtol], solves[rtol] = run_solve_ivp(joint, duration, rtol)
            walls[rtol].append(time.perf_counter() - start)
    res = run_mract(joint, duration, log_every=1)
    mract_s = float(np.median(walls["mract"]))
    out = {"peer_repeat": repeat, "peer_statistic": "median", "mract_wall_s": walls["mract"],
           "speedup_vs_solve_ivp_by_rtol": {}, "max_trajectory_diff_rad_s_by_rtol": {},
           "max_trajectory_diff_rad_by_rtol": {}, "solve_ivp_wall_s_by_rtol": {}, "solve_ivp_calls_by_rtol": {}}
    for rtol in PEER_RTOLS:
        key = f"{rtol:g}"
        dq, dqd = trajectory_diff(res, trajs[rtol])
        out["speedup_vs_solve_ivp_by_rtol"][key] = float(np.median(walls[rtol])) / mract_s
        out["max_trajectory_diff_rad_s_by_rtol"][key] = dqd
        out["max_trajectory_diff_rad_by_rtol"][key] = dq
        out["solve_ivp_wall_s_by_rtol"][key] = walls[rtol]
        out["solve_ivp_calls_by_rtol"][key] = solves[rtol]
    tight = out["max_trajectory_diff_rad_s_by_rtol"][f"{PEER_RTOLS[0]:g}"]
    kept = [r for r in PEER_RTOLS if out["max_trajectory_diff_rad_s_by_rtol"][f"{r:g}"] <= AGREEMENT_SLACK * tight]
    chosen = max(kept)
    out["speedup_rtol"] = chosen
    out["speedup_vs_solve_ivp"] = out["speedup_vs_solve_ivp_by_rtol"][f"{chosen:g}"]
    out["speedup_vs_solve_ivp_rtol1e-4"] = out["speedup_vs_solve_ivp_by_rtol"]["0.0001"]
    out["max_trajectory_diff_rad_s"] = out["max_trajectory_diff_rad_s_by_rtol"][f"{chosen:g}"]
    out["max_trajectory_diff_rad"] = out["max_trajectory_diff_rad_by_rtol"][f"{chosen:g}"]
    return out, trajs[PEER_RTOLS[0]]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds, mract and the peer")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs of each; best and median reported")
    ap.add_argument("--only", choices=("all", "full", "peer"), default="all",
                    help="full: the realtime factors only; peer: the solve_ivp comparison only")
    args = ap.parse_args()
    pinned = pin_one_core()
    joint = config.load("antagonistic-joint")
    out = {"scenario": "antagonistic-joint, 10 kHz plant, 1 kHz compiled PI velocity control, push past q_in",
           "simulated_s": args.duration, "repeat": args.repeat, "cpu_count": os.cpu_count(), "one_core": pinned,
           "load_average_1min_start": os.getloadavg()[0]}

    if args.only in ("all", "full"):
        reduced = realtime(run_mract, joint, args.duration, args.repeat)
        out["realtime_factor"] = reduced["median"]
        out["realtime_factor_best"] = reduced["best"]
        out["realtime_factor_cpu_time"] = reduced["median_cpu"]
        out["ns_per_plant_step"] = reduced["ns_per_plant_step"]
        out["ns_per_plant_step_cpu_time"] = reduced["ns_per_plant_step_cpu"]
        heavy = full_joint(joint)
        free = realtime(run_mract, heavy, args.duration, args.repeat)
        out["realtime_factor_full"] = free["median"]
        out["realtime_factor_full_cpu_time"] = free["median_cpu"]
        out["realtime_factor_full_scenario"] = ("antagonistic-joint free, push past q_in (stick-slip), Bouc-Wen, "
                                                "eddy lag, creep, fluid lag, thermal tracking, Hall 2 kHz + noise "
                                                "+ 12-bit ADC, 17-bit encoder")
        in_python = realtime(lambda a, d: run_mract(a, d, thermal_kernel=False), heavy, args.duration, args.repeat)
        out["realtime_factor_full_thermal_in_python"] = in_python["median"]
        out["realtime_factor_full_thermal_in_python_cpu_time"] = in_python["median_cpu"]
        check = run_mract(heavy, args.duration, log_every=10)
        out["realtime_factor_full_thermal_tracked"] = "thermal" in check.extra
        out["realtime_factor_full_stuck_fraction"] = float(np.mean(np.abs(check.log["qd_rad_s"] - heavy.motor.beta
                                                                          * heavy.motor.speed_rpm * RPM) < 1e-9)
                                                           + np.mean(np.abs(check.log["qd_rad_s"] + heavy.motor.beta
                                                                            * heavy.motor.speed_rpm * RPM) < 1e-9))

        full = {}
        for name in ("dasa-hall", "mra-150"):
            act = config.load(name)
            if act.sensors.hall_bandwidth_Hz == 0.0:
                act = act.replace(**{"sensors.hall_bandwidth_Hz": 2000.0})  # chosen: the Hall path has dynamics
            full[name] = realtime(run_full, act, args.duration, args.repeat)
        out["realtime_factor_full_locked"] = {k: v["median"] for k, v in full.items()}
        out["realtime_factor_full_locked_cpu_time"] = {k: v["median_cpu"] for k, v in full.items()}
        out["realtime_factor_full_bouc_wen"] = min(v["median"] for v in full.values())
        mra = config.load("mra-150").replace(**{"sensors.hall_bandwidth_Hz": 2000.0})
        pre = mra.replace(**{"field.hysteresis": "preisach", "field.preisach_cells": 16})
        preisach = realtime(run_full, pre, args.duration, args.repeat)
        out["realtime_factor_preisach"] = preisach["median"]
        out["realtime_factor_preisach_cpu_time"] = preisach["median_cpu"]
        # profile by ablation: the full mra-150 with one part removed at a time
        parts = {"full": {}, "no hysteresis": {"field.hysteresis": "none"},
                 "no creep": {"field.creep_fraction": 0.0},
                 "ideal sensors": {"sensors.hall_noise_V": 0.0, "sensors.torque_noise_Nm": 0.0,
                                   "sensors.hall_bandwidth_Hz": 0.0, "sensors.torque_bandwidth_Hz": 0.0},
                 "open loop": None}
        prof, prof_cpu = {}, {}
        for label, change in parts.items():
            if change is None:
                fn = lambda a, d: simulate(a, d, currents=lambda t: np.c_[1.0 + 0.5 * np.sin(2 * math.pi * 5 * t), 0 * t])
                r = realtime(fn, mra, args.duration, args.repeat)
            else:
                r = realtime(run_full, mra.replace(**change), args.duration, args.repeat)
            prof[label], prof_cpu[label] = r["ns_per_plant_step"], r["ns_per_plant_step_cpu"]
        out["profile_mra150_ns_per_step"] = prof
        out["profile_mra150_ns_per_step_cpu_time"] = prof_cpu  # the ablation's differences, without other load

    if args.only in ("all", "peer"):
        peer, peer_traj = peer_comparison(joint, args.duration, args.repeat)
        out.update(peer)
        # removing the model difference: the kernel's step shrinks, its trajectory approaches the peer's
        by_rate = {}
        horizon = min(args.duration, 2.0)
        n = int(round(horizon * joint.control.rate_Hz))
        for rate in (10_000.0, 40_000.0, 160_000.0):
            r = run_mract(joint.replace(**{"sim.plant_rate_Hz": rate}), horizon, log_every=1)
            by_rate[f"{rate:g}"] = trajectory_diff(r, peer_traj[:n])[1]
        out["trajectory_diff_by_plant_rate_Hz"] = by_rate
    out["load_average_1min_end"] = os.getloadavg()[0]

    if "realtime_factor" in out:
        print(f"mract: realtime x{out['realtime_factor']:.0f} (reduced), x{out['realtime_factor_full']:.0f} (full: "
              f"free joint, stick-slip, thermal), x{out['realtime_factor_full_bouc_wen']:.0f} (locked Bouc-Wen), "
              f"x{out['realtime_factor_preisach']:.0f} (Preisach 16 cells); medians of {args.repeat}, one core: {pinned}")
        print(f"realtime_factor_full = x{out['realtime_factor_full']:.0f} wall clock, "
              f"x{out['realtime_factor_full_cpu_time']:.0f} CPU time (target >= 1,000 on one core; thermal update in "
              f"Python: x{out['realtime_factor_full_thermal_in_python']:.0f} / "
              f"x{out['realtime_factor_full_thermal_in_python_cpu_time']:.0f}); load average "
              f"{out['load_average_1min_start']:.1f} -> {out['load_average_1min_end']:.1f}")
    if "speedup_vs_solve_ivp" in out:
        print(f"solve_ivp: mract is x{out['speedup_vs_solve_ivp']:.0f} faster at rtol {out['speedup_rtol']:g} (the "
              f"loosest that keeps max |q' - q'_peer| = {out['max_trajectory_diff_rad_s']:.2e} rad/s); by rtol: "
              + ", ".join(f"{k}: x{v:.0f}" for k, v in out["speedup_vs_solve_ivp_by_rtol"].items())
              + f"; medians of {args.repeat}, interleaved")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
