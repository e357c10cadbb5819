"""Throughput of the virtual bench vs the plant a user would write with scipy's solve_ivp.

Scenario: the antagonistic joint (configs/antagonistic-joint.toml) for 10 s simulated, 10 kHz plant,
1 kHz PI velocity controller with antagonistic allocation (the safe-energy controller), reciprocating
at +-3.5 deg/s with an external push past the input speed, so the run has active, stuck and braking
phases. mract: `mract.sim.loop.simulate` with the compiled controller; JIT compilation is excluded
by a warm-up run. Peer: the same plant states (per clutch: amplifier integrator, coil current, field
after eddy lag, yield stress after the fluid lag; joint angle and speed) as an ODE for
`scipy.integrate.solve_ivp` (RK45), restarted at each 1 kHz controller tick (zero-order hold) and at
slip events, which switch between slipping and stuck right-hand sides, as a user without mract would
write it. Both run the same controller code path in Python for the peer (no compiled help).

Prints a human summary, then JSON last: realtime_factor, speedup_vs_solve_ivp and the raw timings.
Usage: python benchmarks/sim_throughput.py [--duration 10] [--peer-duration 2]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from mract import config
from mract.control.allocation import allocate_antagonistic
from mract.control.controllers import antagonistic_velocity
from mract.physics import fluid
from mract.sim.loop import RPM, simulate
from mract.sim.plant import viscous_coefficient, yield_coefficient

DEG = math.pi / 180.0


def reference(t):
    return np.where(np.floor(np.asarray(t) / 2.5) % 2 == 0, 1.0, -1.0) * 3.5 * DEG


def push(t):
    """An 18 N m half-sine push from 0.8 s to 1.8 s (past the 6 deg/s input speed)."""
    t = np.asarray(t, dtype=float)
    out = np.zeros_like(t)
    inside = (t > 0.8) & (t < 1.8)
    out[inside] = -18.0 * np.sin(math.pi * (t[inside] - 0.8))
    return out


def run_mract(act, duration):
    ctrl = antagonistic_velocity(rate_hz=act.control.rate_Hz, motor_rpm=act.motor.speed_rpm, reference=reference)
    return simulate(act, duration, controller=ctrl, t_ext=push)


class SolveIvpPlant:
    """The antagonistic joint as a user would write it for solve_ivp: modes switched by events."""

    def __init__(self, act):
        self.act = act
        c, f = act.coil, act.field
        self.wc = 2 * math.pi * c.amplifier_bandwidth_Hz
        self.k_yield = yield_coefficient(act)
        self.k_b = viscous_coefficient(act)
        self.qin = act.motor.beta * act.motor.speed_rpm * RPM

    def field_rhs(self, x, i_cmd):
        """d/dt of (integrator, current, B, tau) for each clutch, and T_m."""
        c, f, fl = self.act.coil, self.act.field, self.act.fluid
        out = np.zeros(8)
        t_m = np.zeros(2)
        for k in range(2):
            integ, i, b, tau = x[4 * k: 4 * k + 4]
            err = min(max(i_cmd[k], -c.current_limit_A), c.current_limit_A) - i
            v = self.wc * c.inductance_H * err + integ
            clamped = abs(v) > c.supply_voltage_V
            v = max(min(v, c.supply_voltage_V), -c.supply_voltage_V)
            out[4 * k] = 0.0 if clamped else self.wc * c.resistance_ohm * err
            out[4 * k + 1] = (v - c.resistance_ohm * i) / c.inductance_H
            b_static = f.saturation_T * math.tanh(f.gain_T_per_A * i / f.saturation_T)
            out[4 * k + 2] = (b_static - b) / f.eddy_time_constant_s
            tau_target = float(fluid.yield_stress_mrf132dg(b))
            out[4 * k + 3] = (tau_target - tau) / fl.response_time_s
            t_m[k] = self.k_yield * tau + self.act.clutch.drag_torque_Nm
        return out, t_m

    def rhs(self, t, x, i_cmd, modes, stuck_speed):
        m = self.act.mechanics
        dx = np.zeros_like(x)
        dx[:8], t_m = self.field_rhs(x, i_cmd)
        q, v = x[8], x[9]
        if stuck_speed is not None:
            dx[8] = stuck_speed
            return dx
        torque = float(push(t))
        for k, (sign, mode) in enumerate(zip((1.0, -1.0), modes)):
            torque += mode * t_m[k] + self.k_b * (sign * self.qin - v)
        dx[8] = v
        dx[9] = (torque - m.damping_Nm_s_per_rad * v) / m.inertia_kg_m2
        return dx

    def stuck_demand(self, t, x, i_cmd, stuck_k):
        """Torque the stuck clutch must give to hold q'' = 0, and its capacity."""
        m = self.act.mechanics
        _, t_m = self.field_rhs(x, i_cmd)
        v = x[9]
        other = 1 - stuck_k
        sign_o = 1.0 if other == 0 else -1.0
        slip_o = sign_o * self.qin - v
        t_other = math.copysign(t_m[other], slip_o) + self.k_b * slip_o
        demand = m.damping_Nm_s_per_rad * v - float(push(t)) - t_other
        return demand, t_m[stuck_k]


def run_solve_ivp(act, duration):
    plant = SolveIvpPlant(act)
    dt_c = 1.0 / act.control.rate_Hz
    x = np.zeros(10)
    x[3] = x[7] = float(fluid.yield_stress_mrf132dg(0.0))
    ctrl = dict(q_prev=0.0, vel=0.0, integ=0.0)
    res_q = 2 * math.pi / 2**act.sensors.encoder_bits
    stuck = None  # index of the stuck clutch, if any
    skip = None  # clutch whose event just fired: its surface is where the next solve starts
    modes = [1.0, -1.0]
    n_ticks = int(round(duration / dt_c))
    solves = 0
    for tick in range(n_ticks):
        t0 = tick * dt_c
        # the same PI + allocation as the compiled controller, in Python
        q_meas = math.floor(x[8] / res_q + 0.5) * res_q
        raw = (q_meas - ctrl["q_prev"]) / dt_c if tick else 0.0
        ctrl["q_prev"] = q_meas
        ctrl["vel"] += dt_c / (0.01 + dt_c) * (raw - ctrl["vel"])
        err = float(reference(t0)) - ctrl["vel"]
        ctrl["integ"] = min(max(ctrl["integ"] + 300.0 * err * dt_c, -15.0), 15.0)
        i_cmd = allocate_antagonistic(60.0 * err + ctrl["integ"], 75.0, 0.01, 0.0, 0.2)
        t, t_end = t0, t0 + dt_c
        while t < t_end - 1e-12:
            if stuck is not None:
                speed = plant.qin if stuck == 0 else -plant.qin

                def breakaway(tt, xx, *_, k=stuck):
                    demand, cap = plant.stuck_demand(tt, xx, i_cmd, k)
                    return cap - abs(demand)

                breakaway.terminal = True
                sol = solve_ivp(plant.rhs, (t, t_end), x, args=(i_cmd, modes, speed), events=breakaway,
                                max_step=dt_c, rtol=1e-6, atol=1e-9)
                solves += 1
                x, t = sol.y[:, -1].copy(), sol.t[-1]
                x[9] = speed
                if sol.status == 1:
                    demand, _ = plant.stuck_demand(t, x, i_cmd, stuck)
                    modes[stuck] = 1.0 if demand > 0 else -1.0
                    skip, stuck = stuck, None
            else:
                def cross0(tt, xx, *_):
                    return xx[9] - plant.qin

                def cross1(tt, xx, *_):
                    return xx[9] + plant.qin

                cross0.terminal = cross1.terminal = True
                watched = [(k, ev) for k, ev in ((0, cross0), (1, cross1)) if k != skip]
                sol = solve_ivp(plant.rhs, (t, t_end), x, args=(i_cmd, modes, None), events=[ev for _, ev in watched],
                                max_step=dt_c, rtol=1e-6, atol=1e-9)
                solves += 1
                x, t = sol.y[:, -1].copy(), sol.t[-1]
                skip = None
                if sol.status == 1:
                    k = next(k for (k, _), te in zip(watched, sol.t_events) if te.size)
                    x[9] = plant.qin if k == 0 else -plant.qin
                    demand, cap = plant.stuck_demand(t, x, i_cmd, k)
                    if abs(demand) <= cap:
                        stuck = k
                    else:
                        modes[k] = 1.0 if demand > 0 else -1.0
                        skip = k  # it passes through: do not re-detect the surface it starts on
    return x, solves


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds for mract")
    ap.add_argument("--peer-duration", type=float, default=2.0,
                    help="simulated seconds for solve_ivp (its cost is linear in time; scaled to --duration)")
    ap.add_argument("--repeat", type=int, default=10, help="mract runs; the fastest counts (timer noise)")
    args = ap.parse_args()
    act = config.load("antagonistic-joint")

    for _ in range(2):  # JIT compilation and first-touch of memory, excluded
        run_mract(act, args.duration)
    times = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        res = run_mract(act, args.duration)
        times.append(time.perf_counter() - start)
    mract_s = min(times)

    start = time.perf_counter()
    x_peer, solves = run_solve_ivp(act, args.peer_duration)
    peer_s = (time.perf_counter() - start) * args.duration / args.peer_duration

    short = run_mract(act, args.peer_duration)
    agreement = abs(x_peer[9] - short.log["qd_rad_s"][-1])
    out = {
        "scenario": "antagonistic-joint, 10 kHz plant, 1 kHz compiled PI velocity control, push past q_in",
        "simulated_s": args.duration,
        "plant_steps": int(round(args.duration * act.sim.plant_rate_Hz)),
        "mract_wall_s": mract_s,
        "mract_wall_s_all": times,
        "realtime_factor": args.duration / mract_s,
        "realtime_factor_median": args.duration / float(np.median(times)),
        "ns_per_plant_step": mract_s / (args.duration * act.sim.plant_rate_Hz) * 1e9,
        "solve_ivp_wall_s_scaled": peer_s,
        "solve_ivp_simulated_s": args.peer_duration,
        "solve_ivp_calls": solves,
        "speedup_vs_solve_ivp": peer_s / mract_s,
        "final_speed_difference_rad_s": agreement,
        "peak_speed_deg_s": float(np.max(np.abs(res.log["qd_rad_s"])) / DEG),
    }
    print(f"mract: {args.duration:g} s simulated in {mract_s * 1e3:.1f} ms -> realtime x{out['realtime_factor']:.0f}")
    print(f"solve_ivp: {peer_s:.2f} s for the same (scaled from {args.peer_duration:g} s) -> mract is "
          f"x{out['speedup_vs_solve_ivp']:.0f} faster")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
