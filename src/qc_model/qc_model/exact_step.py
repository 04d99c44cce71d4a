"""The plant's exact step with the realistic options (contract section 3): an actuator that
saturates and lags, and a wheel that can leave the road.

Over one sample the held command ``u`` is clipped to ``±force_limit`` (``c``), and the applied
force ``f`` follows it, ``tau f' = c - f`` (a fifth state; with ``tau = 0``, ``f = c``). The road
is linear between its samples, as in ``qc_model.discretize``. With ``tire_lift_off`` the tyre
force cannot pull: the total tyre load ``F = F_static + k2 (zr - z2) + b2 (zr' - z2')``
(``F_static = (M1 + M2) g``, ``VehicleParameters.static_tire_load``) is replaced by
``max(F, 0)``. Within each phase (contact or airborne) the motion is linear, so each is
integrated exactly by a matrix exponential of the model augmented with the inputs' dynamics;
the instant F crosses zero is found inside the step with Brent's method on the exact solution,
to well below 1e-9 s.

With ``actuator`` ``semi_active`` a controllable damper replaces ``b1``: ``qc_model.damped_step``
steps that car (``make_step`` makes the step for any options).

With every option off the step is ``qc_model.discretize``'s, unchanged, so default trajectories
stay what they were to the last bit.
"""

from dataclasses import dataclass, replace

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

from qc_model.discretize import discretize
from qc_model.model import StateSpace
from qc_model.ranges import ACTUATOR_TIME_CONSTANT_RANGE, FORCE_LIMIT_RANGE, check_range
from qc_model.semi_active import DEFAULT_DAMPING_RANGE, check_actuator, check_damping_range
from qc_model.vehicle import VehicleParameters

__all__ = ['ActuatorTyreOptions', 'ExactStep', 'PhaseMaps', 'StepResult']

_SCAN = 8
"""Points per step at which the tyre load is looked at for a sign change: a contact or flight
shorter than dt / 8 that starts and ends inside one step can be missed (a grazing touch)."""
_ROOT_TOLERANCE = 1e-13
"""Absolute tolerance on a switching instant [s]."""
_MAX_SWITCHES = 64
"""Contact changes handled within one step at most (a bound on chattering at the edge)."""


@dataclass(frozen=True)
class ActuatorTyreOptions:
    """The realistic options of the plant, all off by default.

    Attributes
    ----------
    force_limit : float
        Largest applied force magnitude [N]; 0 = no limit.
    actuator_time_constant : float
        tau of the first-order lag of the applied force behind the clipped command [s]; 0 = none.
    tire_lift_off : bool
        The tyre force never pulls: the wheel may leave the road.
    actuator : str
        ``active`` (a force actuator beside ``b1``) or ``semi_active`` (a controllable damper in
        its place; ``actuator_time_constant`` is then its valve's lag).
    damping_range : tuple
        ``(c_min, c_max)`` of the semi-active damper [N s/m].
    """

    force_limit: float = 0.0
    actuator_time_constant: float = 0.0
    tire_lift_off: bool = False
    actuator: str = 'active'
    damping_range: tuple = DEFAULT_DAMPING_RANGE

    def __post_init__(self):
        for name, bounds in (('force_limit', FORCE_LIMIT_RANGE),
                             ('actuator_time_constant', ACTUATOR_TIME_CONSTANT_RANGE)):
            reason = check_range(name, getattr(self, name), bounds)
            if reason:
                raise ValueError(reason + ' (0 = off)')
        reason = check_actuator(self.actuator) or check_damping_range(self.damping_range)
        if reason:
            raise ValueError(reason)
        object.__setattr__(self, 'damping_range', tuple(float(c) for c in self.damping_range))

    @classmethod
    def from_parameters(cls, values: dict):
        """The options a plant's parameters (or a recording of them) say; absent ones are off."""
        return cls(float(values.get('force_limit', 0.0)),
                   float(values.get('actuator_time_constant', 0.0)),
                   bool(values.get('tire_lift_off', False)),
                   values.get('actuator', 'active'),
                   tuple(values.get('damping_range', DEFAULT_DAMPING_RANGE)))

    @property
    def semi_active(self) -> bool:
        return self.actuator == 'semi_active'

    @property
    def enabled(self) -> bool:
        return bool(self.force_limit or self.actuator_time_constant or self.tire_lift_off
                    or self.semi_active)

    def plain_car(self) -> 'ActuatorTyreOptions':
        """The passive car every comparison is against: these options with the force
        actuator (given no force, the plain car with ``b1``), never the controllable damper."""
        return replace(self, actuator='active')

    def parameters(self) -> dict:
        """The plant's parameters that set these options."""
        return {'force_limit': self.force_limit,
                'actuator_time_constant': self.actuator_time_constant,
                'tire_lift_off': self.tire_lift_off, 'actuator': self.actuator,
                'damping_range': list(self.damping_range)}

    def describe(self) -> str:
        """The options that are on, in words ('' if none)."""
        parts = []
        if self.semi_active:
            low, high = self.damping_range
            parts.append(f'semi-active damper [{low:g}, {high:g}] N s/m')
        if self.force_limit:
            parts.append(f'force limit {self.force_limit:g} N')
        if self.actuator_time_constant:
            parts.append(f'{"valve" if self.semi_active else "actuator"} lag '
                         f'{self.actuator_time_constant:g} s')
        if self.tire_lift_off:
            parts.append('wheel lift-off')
        return ', '.join(parts)


@dataclass(frozen=True)
class StepResult:
    """One step from t_k to t_{k+1}.

    Attributes
    ----------
    state : ndarray, shape (4,)
        ``[z1, z1', z2, z2']`` at t_{k+1}.
    applied_force : float
        The force applied just before t_{k+1} [N]: f(t_{k+1}) with a lag (the lag's state, what
        the next step starts from), else the clipped command held over the step.
    time_airborne : float
        Time within the step the wheel was off the road [s].
    accelerations : tuple or None
        ``(z1'', z2'')`` just before t_{k+1} [m/s^2] (the motion of the step that ended); None
        for the ideal car, whose ``ExactStep.ideal_accelerations`` computes them when asked
        (most steps nobody reads them).
    damping : float or None
        The semi-active damper's coefficient held over the step, ``c_k`` [N s/m] (what the
        next step's valve starts from); None with the force actuator. ``applied_force`` is then
        the damper's force at the step's start, ``-c_k v_k``.
    """

    state: np.ndarray
    applied_force: float
    time_airborne: float
    accelerations: tuple
    damping: float = None


class ExactStep:
    """Exact step of length ``dt`` [s] of ``model`` (absolute coordinates) with ``options``.

    Parameters
    ----------
    model : StateSpace
        The car, ``x' = A x + B f + E [zr, zr']``.
    vehicle : VehicleParameters
        Its parameters (masses and tyre, for the tyre load).
    dt : float
        Sample time [s].
    options : ActuatorTyreOptions
    road_under_tire : bool
        False when the road enters as a force (``road_input`` force): the tyre then sees a flat
        road.
    """

    steps_damper = False
    """Whether it steps the semi-active damper (``qc_model.damped_step.DampedStep`` does)."""

    def __init__(self, model: StateSpace, vehicle: VehicleParameters, dt: float,
                 options: ActuatorTyreOptions = ActuatorTyreOptions(),
                 road_under_tire: bool = True):
        self.plain = discretize(model, dt)
        self.dt = self.plain.dt
        self.options = options
        self._model = model
        self._semi = options.semi_active
        if self._semi and not self.steps_damper:
            raise ValueError('a semi-active damper is stepped by qc_model.damped_step.DampedStep '
                             '(make_step), not ExactStep')
        # the valve's lag acts on the coefficient, from step to step: no force state
        self._lag = options.actuator_time_constant > 0.0 and not self._semi
        n = 5 if self._lag else 4
        # augmented X = [x (4), f (with a lag), c, zr, s, 1]: c' = 0, zr' = s, s' = 0, 1' = 0
        self._c, self._zr, self._s, self._one = n, n + 1, n + 2, n + 3
        size = n + 4
        contact = np.zeros((size, size))
        contact[:4, :4] = model.A
        if self._lag:
            tau = options.actuator_time_constant
            contact[:4, 4] = model.B[:, 0]
            contact[4, 4], contact[4, self._c] = -1.0 / tau, 1.0 / tau
        else:
            contact[:4, self._c] = model.B[:, 0]
        contact[:4, self._zr] = model.E[:, 0]
        contact[:4, self._s] = model.E[:, 1]
        contact[self._zr, self._s] = 1.0
        m2, k2, b2 = vehicle.unsprung_mass, vehicle.tire_stiffness, vehicle.tire_damping
        static_load = vehicle.static_tire_load
        # total tyre load on the wheel, upward: h . X
        self._load = np.zeros(size)
        self._load[self._one], self._load[2], self._load[3] = static_load, -k2, -b2
        if road_under_tire:
            self._load[self._zr], self._load[self._s] = k2, b2
        # airborne: the tyre's dynamic load is gone and gravity is no longer carried, i.e. the
        # wheel's row loses (load - F_static) / M2 and gains -F_static / M2
        airborne = contact.copy()
        airborne[3, :] -= self._load / m2
        self._phases = {False: contact, True: airborne}
        # far above the rounding between step_many's scan and step's own [N]
        self._contact_margin = 1e-6 * max(static_load, 1.0)
        self.initial_damping = None  # the semi-active damper's c_{-1} (``DampedStep``)
        self._maps = PhaseMaps(self._phases, self.dt)
        if options.enabled and not self._semi:  # made once (the ideal car takes plain's step)
            for phase in (False, True):
                self._maps.full(phase), self._maps.scan(phase)
        if options.tire_lift_off:  # the load at each scan point of a contact step, at once
            self._scan_loads = np.array([self._load @ np.linalg.matrix_power(
                self._maps.scan(False), j) for j in range(1, _SCAN + 1)])

    def clip(self, command: float) -> float:
        """The command after the force limit [N]."""
        limit = self.options.force_limit
        return min(max(command, -limit), limit) if limit > 0.0 else command

    def ideal_accelerations(self, x, force: float, road_height: float,
                            road_rate: float) -> tuple:
        """``(z1'', z2'')`` [m/s^2] of the ideal car in state ``x`` under ``force`` [N] on the
        road ``road_height`` [m], ``road_rate`` [m/s]."""
        with np.errstate(over='ignore', invalid='ignore'):  # a diverged state is reported
            derivative = self._model.A @ x + self._model.B[:, 0] * force \
                + self._model.E @ np.array([road_height, road_rate])
        return float(derivative[1]), float(derivative[3])

    def step(self, x, applied_force: float, command: float, road_now: float,
             road_next: float, damping: float = None) -> StepResult:
        """Step from ``x`` ``(4,)`` and the force applied just before (the lag's state; unused
        without a lag) [N] under ``command`` [N], the road going from ``road_now`` to
        ``road_next`` [m]; ``damping``: the semi-active damper's coefficient of the step before
        (None at an episode's start; unused with the force actuator: ``DampedStep``'s)."""
        c = self.clip(command)
        s = (road_next - road_now) / self.dt
        if not self.options.enabled:
            return StepResult(self.plain.step(x, c, road_now, road_next), c, 0.0, None)
        X = np.empty(len(self._load))
        X[:4] = x
        if self._lag:
            X[4] = applied_force
        X[self._c], X[self._zr], X[self._s], X[self._one] = c, road_now, s, 1.0
        X, phase, airborne = self._integrate(X, self._maps)
        derivative = self._maps.matrices[phase] @ X
        f = float(X[4]) if self._lag else c
        return StepResult(X[:4].copy(), f, airborne,
                          (float(derivative[1]), float(derivative[3])))

    def step_many(self, states, applied_forces, commands, road_now: float,
                  road_next: float):
        """``step`` for p cars at once on one road (the offline tuner's episodes): ``states``
        ``(4, p)``, ``applied_forces`` and ``commands`` ``(p,)`` [N]; returns the next states
        ``(4, p)`` and applied forces ``(p,)``.

        A car in contact for the whole step (every scan point's tyre load clearly pressing)
        takes the same matrix product ``step`` takes; any other (starting airborne, or leaving
        or touching the road within the step) is stepped by ``step`` itself, so the result is
        the plant's to rounding whichever way it went.
        """
        states = np.asarray(states, dtype=float)
        commands = np.asarray(commands, dtype=float)
        c = commands
        limit = self.options.force_limit
        if limit > 0.0:
            c = np.clip(c, -limit, limit)
        if not self.options.enabled:
            return (self.plain.phi @ states + np.outer(self.plain.gamma[:, 0], c)
                    + (self.plain.gamma[:, 1] * road_now + self.plain.gamma[:, 2] * road_next)
                    [:, None], c)
        X = np.empty((len(self._load), states.shape[1]))
        X[:4] = states
        if self._lag:
            X[4] = applied_forces
        X[self._c], X[self._zr] = c, road_now
        X[self._s], X[self._one] = (road_next - road_now) / self.dt, 1.0
        following = self._maps.full(False) @ X
        if self.options.tire_lift_off:
            with np.errstate(over='ignore', invalid='ignore'):
                loads = np.vstack([self._load @ X, self._scan_loads @ X])
            unclear = np.isfinite(loads).all(axis=0) & ~(loads.min(axis=0) > self._contact_margin)
            for column in np.flatnonzero(unclear):
                one = self.step(states[:, column], float(X[4, column]) if self._lag else 0.0,
                                float(commands[column]), road_now, road_next)
                following[:4, column] = one.state
                if self._lag:
                    following[4, column] = one.applied_force
        applied = following[4] if self._lag else c
        return following[:4], applied

    # lift-off: contact and flight phases inside one step
    def _starts_airborne(self, X, maps) -> bool:
        if not self.options.tire_lift_off:
            return False
        load = self._load @ X
        if load != 0.0:
            return load < 0.0
        return self._load @ (maps.matrices[False] @ X) < 0.0  # on the edge: where it goes

    def _integrate(self, X, maps):
        """X at the step's end, the phase it ends in, and the time spent airborne [s]."""
        phase = self._starts_airborne(X, maps)
        if not self.options.tire_lift_off:
            return maps.full(phase) @ X, phase, 0.0
        elapsed, airborne = 0.0, 0.0
        for _ in range(_MAX_SWITCHES):
            remaining = self.dt - elapsed
            switch = self._first_switch(X, phase, remaining, elapsed == 0.0, maps)
            span = remaining if switch is None else switch
            X = (maps.full(phase) if elapsed == 0.0 and switch is None
                 else expm(maps.matrices[phase] * span)) @ X
            airborne += span if phase else 0.0
            if switch is None:
                return X, phase, airborne
            elapsed += switch
            phase = not phase
        # chattering at the edge of contact: end the step in the phase it is in
        X = expm(maps.matrices[phase] * (self.dt - elapsed)) @ X
        return X, phase, airborne + (self.dt - elapsed if phase else 0.0)

    def _first_switch(self, X, phase, remaining, whole_step, maps):
        """Time from now [s] at which the tyre load leaves ``phase``'s sign within
        ``remaining``, or None."""
        scan = maps.scan(phase) if whole_step else expm(maps.matrices[phase] * remaining / _SCAN)
        matrix, sign = maps.matrices[phase], (-1.0 if phase else 1.0)  # inside: sign * load > 0

        def inside_load(t):  # > 0 while the phase holds
            return sign * float(self._load @ (expm(matrix * t) @ X))

        t_low, here = 0.0, X
        for j in range(1, _SCAN + 1):
            here = scan @ here
            if sign * float(self._load @ here) >= 0.0:
                t_low = remaining * j / _SCAN
                continue
            t_high = remaining * j / _SCAN
            if inside_load(t_low) <= 0.0:  # at a switch the load is zero to rounding
                t_low = _inside_after(inside_load, t_low, t_high)
            if t_low is None or inside_load(t_high) >= 0.0:
                return None  # a grazing touch, shorter than the scan resolves
            return brentq(inside_load, t_low, t_high, xtol=_ROOT_TOLERANCE, rtol=1e-15)
        return None


class PhaseMaps:
    """The augmented matrices of the contact (False) and flight (True) phases, and their
    exponentials over a step and over an eighth of one, each made when first asked for."""

    def __init__(self, matrices: dict, dt: float):
        self.matrices, self._dt = matrices, dt
        self._full, self._scan = {}, {}

    def full(self, phase: bool) -> np.ndarray:
        if phase not in self._full:
            self._full[phase] = expm(self.matrices[phase] * self._dt)
        return self._full[phase]

    def scan(self, phase: bool) -> np.ndarray:
        if phase not in self._scan:
            self._scan[phase] = expm(self.matrices[phase] * self._dt / _SCAN)
        return self._scan[phase]


def _inside_after(inside_load, t_low, t_high):
    """A time in (t_low, t_high) at which the phase still holds, or None."""
    for fraction in (1e-9, 1e-6, 1e-3):
        t = t_low + (t_high - t_low) * fraction
        if inside_load(t) > 0.0:
            return t
    return None
