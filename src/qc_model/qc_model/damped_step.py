"""The exact step of the car with a semi-active damper (contract section 3): the controller's
command is the force wanted of the damper; the coefficient ``c_k`` it sets
(``qc_model.semi_active``) replaces ``b1`` and is held over the step, so each phase of the step
(contact, flight) is still linear and integrated exactly, by a matrix exponential of the model
of that coefficient, made each step. Everything else is ``qc_model.exact_step``'s: the road
linear between its samples, the tyre that cannot pull and the instant it leaves the road.
"""

import numpy as np
from scipy.linalg import expm

from qc_model.exact_step import _SCAN, ExactStep, PhaseMaps, StepResult
from qc_model.semi_active import damper_matrix, initial_damping, next_damping, valve_fraction

__all__ = ['DampedStep', 'make_step']


def make_step(model, vehicle, dt, options, road_under_tire: bool = True) -> ExactStep:
    """The exact step for ``options``: ``DampedStep`` with the semi-active damper."""
    kind = DampedStep if options.semi_active else ExactStep
    return kind(model, vehicle, dt, options, road_under_tire)


class DampedStep(ExactStep):
    """``ExactStep`` of the car whose damper is semi-active (``options.semi_active``); its
    ``initial_damping`` is ``c_{-1}``, the car's ``b1`` clipped into the range."""

    steps_damper = True

    def __init__(self, model, vehicle, dt, options, road_under_tire: bool = True):
        super().__init__(model, vehicle, dt, options, road_under_tire)
        size = len(self._load)
        # A of coefficient c is A + (c - b1) D
        self._damper = np.zeros((size, size))
        self._damper[:4, :4] = damper_matrix(vehicle)
        self._b1 = vehicle.suspension_damping
        self._valve = valve_fraction(self.dt, options.actuator_time_constant)
        self.initial_damping = initial_damping(self._b1, options.damping_range)

    def damping(self, previous, wanted, x):
        """The coefficient ``c_k`` [N s/m] the wanted force ``wanted`` [N] (the command after
        the force limit) sets in state ``x`` (``(4,)``, or ``(4, p)`` with arrays), after
        ``c_{k-1}`` (``previous``; None: the episode's first step)."""
        previous = self.initial_damping if previous is None else previous
        return next_damping(previous, wanted, x[1] - x[3], self.options.damping_range,
                            self._valve)

    def _damped(self, damping: float) -> PhaseMaps:
        shift = (damping - self._b1) * self._damper
        return PhaseMaps({phase: matrix + shift for phase, matrix in self._phases.items()},
                         self.dt)

    def _start(self, x, road_now: float, road_next: float):
        """The augmented state at the step's start: the car, no force, the road."""
        X = np.zeros((len(self._load),) + np.shape(x)[1:])
        X[:4] = x
        X[self._zr], X[self._s], X[self._one] = road_now, (road_next - road_now) / self.dt, 1.0
        return X

    def step(self, x, applied_force: float, command: float, road_now: float,
             road_next: float, damping: float = None) -> StepResult:
        """Step from ``x`` ``(4,)`` under the wanted force ``command`` [N], the road going from
        ``road_now`` to ``road_next`` [m]; ``damping``: ``c_{k-1}`` (None at an episode's
        start). ``applied_force`` (the force actuator's lag) is unused. The result's
        ``applied_force`` is the damper's force at the step's start, ``-c_k v_k``."""
        coefficient = float(self.damping(damping, self.clip(command), x))
        maps = self._damped(coefficient)
        X, phase, airborne = self._integrate(self._start(x, road_now, road_next), maps)
        derivative = maps.matrices[phase] @ X
        return StepResult(X[:4].copy(), -coefficient * float(x[1] - x[3]), airborne,
                          (float(derivative[1]), float(derivative[3])), coefficient)

    def step_many_damped(self, states, dampings, commands, road_now: float, road_next: float):
        """``step`` for p cars at once on one road (the offline tuner's episodes): ``states``
        ``(4, p)``, ``dampings`` ``(p,)`` each car's ``c_{k-1}`` (None at the episode's start),
        ``commands`` ``(p,)`` [N]; returns the next states ``(4, p)``, the damper forces at the
        step's start ``-c_k v_k`` ``(p,)`` [N], ``c_k`` ``(p,)`` and the body's accelerations
        just before the step's end ``(p,)`` [m/s^2] (``sensors``'s). The exponentials of the p
        coefficients are made at once (scipy's stacked ``expm``); a car that leaves or touches
        the road within the step is stepped by ``step``."""
        states = np.asarray(states, dtype=float)
        commands = np.asarray(commands, dtype=float)
        limit = self.options.force_limit
        wanted = np.clip(commands, -limit, limit) if limit > 0.0 else commands
        X = self._start(states, road_now, road_next)
        with np.errstate(over='ignore', invalid='ignore'):
            coefficients = self.damping(dampings, wanted, states)
            matrices = self._phases[False][None] + np.multiply.outer(
                np.nan_to_num(coefficients) - self._b1, self._damper)
            following = np.einsum('pij,jp->ip', expm(matrices * self.dt), X)
            if self.options.tire_lift_off:
                for column in self._unclear(matrices, X):
                    one = self.step(states[:, column], 0.0, float(commands[column]), road_now,
                                    road_next, None if dampings is None
                                    else float(dampings[column]))
                    following[:4, column] = one.state
            # z1'' at the end: row z1'' of A is the same in contact and in flight
            body = np.einsum('pj,jp->p', matrices[:, 1, :], following)
        return following[:4], -coefficients * (states[1] - states[3]), coefficients, body

    def _unclear(self, matrices, X):
        """The cars whose tyre load is not clearly pressing at every scan point of the step."""
        scan, here, loads = expm(matrices * (self.dt / _SCAN)), X, [self._load @ X]
        for _ in range(_SCAN):
            here = np.einsum('pij,jp->ip', scan, here)
            loads.append(self._load @ here)
        loads = np.vstack(loads)
        unclear = np.isfinite(loads).all(axis=0) & ~(loads.min(axis=0) > self._contact_margin)
        return np.flatnonzero(unclear)
