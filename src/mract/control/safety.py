"""Safety layer: the kinetic-energy motor-speed limit of paper C (eq. 11-15)."""

from __future__ import annotations

from dataclasses import dataclass

from mract.config import Actuator
from mract.errors import InputError
from mract.physics.mechanics import motor_speed_limit
from mract.sim.loop import RPM

# paper C's safety figures: the kinetic-energy limit of its joint 2 tests (10 mJ), and the current it
# energizes the clutches with (0.2 A, 15 N m)
LAMBDA_MAX_J = 0.010
I_MAX_A = 0.2


@dataclass(frozen=True)
class EnergyLimit:
    """E_k = J q'^2 / 2 <= lambda_max while the joint stays in the active region |q'| <= q_in.

    Paper C eq. 15: q_mot <= sqrt(2 lambda_max / (J beta^2)). Inside the active region the pair
    cannot drive the joint faster than its inputs, so bounding the motor speed bounds the energy
    the actuator itself can give the link; external pushes beyond it meet braking clutches.
    """

    lambda_max_J: float

    def motor_rpm(self, act: Actuator) -> float:
        if not self.lambda_max_J > 0:
            raise InputError("lambda_max_J", self.lambda_max_J, "> 0")
        rpm = motor_speed_limit(self.lambda_max_J, act.mechanics.inertia_kg_m2, act.motor.beta) / RPM
        return min(rpm, act.motor.speed_limit_rpm)

    def input_speed(self, act: Actuator) -> float:
        """The clutch input speed q_in = beta q_mot that the limit allows, rad/s."""
        return act.motor.beta * self.motor_rpm(act) * RPM
