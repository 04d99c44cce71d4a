"""Particle swarm optimisation: the paper's Gbest inertia-weight-modified PSO and two standard
variants, as an ask/tell swarm with a seed and a checkpointable state (ROS-free).

Written here because no well-kept Python library implements the paper's Gbest-IWM weight (pyswarms
and others offer only the standard inertia and constriction forms, and not an ask/tell loop that a
tuner can spread over middleware workers and checkpoint).

    swarm = ParticleSwarm(PsoSettings(population=20, iterations=50, seed=7))
    while not swarm.done:
        costs = [cost(x) for x in swarm.ask()]   # any order, any workers
        swarm.tell(costs)
    swarm.best_position, swarm.best_cost, swarm.history

Every variant moves particle i by ``v <- w v + c1 r1 (pbest_i - x) + c2 r2 (gbest - x)``,
``x <- x + v``, with ``r1``, ``r2`` uniform in [0, 1] per particle and dimension (the paper's
eq. (1) prints ``(pbest - V)`` and "between one and four": ``docs/paper_errata.md``):

- ``gbest_iwm`` (the paper): ``w_i = 1.1 - f(gbest) / f(pbest_i)`` per particle (costs >= 0), or,
  with ``iwm_average``, one ``w = 1.1 - f(gbest) / mean_i f(pbest_i)`` for the swarm (the reading
  of one public implementation). A particle whose pbest is +inf gets w = 1.1.
- ``inertia`` (Shi & Eberhart): w falls linearly from ``inertia_start`` to ``inertia_end``.
- ``constriction`` (Clerc & Kennedy): ``v <- chi (v + c1 r1 (...) + c2 r2 (...))`` with
  ``chi = 2 / |2 - phi - sqrt(phi^2 - 4 phi)|``, ``phi = c1 + c2 > 4``; c1 = c2 = 2.05 (the
  default for this variant) gives chi = 0.7298 and chi c = 1.49618.

Non-finite costs (an unstable controller, a NaN) count as +inf: such a particle never becomes a
pbest or the gbest, and no NaN enters the swarm. Known designs may seed the first particles
(``initial``); the others start uniform in the bounds. Velocities are clamped to
``velocity_clamp`` times each dimension's range (0: no clamp); a particle leaving the bounds
is put back by ``boundary``: ``clip`` (onto the bound, that velocity component zeroed) or
``reflect`` (mirrored inside, that velocity component reversed). Initial velocities are 0.
"""

from dataclasses import asdict, dataclass, field
import math

import numpy as np

from qc_model.choices import not_allowed
from qc_tuner.samplers import checked_initial, plain_cost, settings_from_dict

__all__ = ['BOUNDARIES', 'PAPER_LOWER', 'PAPER_UPPER', 'ParticleSwarm', 'PsoSettings',
           'VARIANTS', 'constriction_factor']

VARIANTS = ('gbest_iwm', 'inertia', 'constriction')
BOUNDARIES = ('clip', 'reflect')
PAPER_LOWER = (-1000.0, -1000.0, -1000.0, -1000.0)    # the paper's Table 2
PAPER_UPPER = (100000.0, 100000.0, 100.0, 100.0)
_DEFAULT_C = {'gbest_iwm': 2.0, 'inertia': 2.0, 'constriction': 2.05}


def constriction_factor(c1: float, c2: float) -> float:
    """Clerc and Kennedy's chi for ``phi = c1 + c2``; ValueError unless phi > 4."""
    phi = c1 + c2
    if not phi > 4.0:
        raise ValueError(f'constriction needs c1 + c2 > 4, got c1 = {c1!r}, c2 = {c2!r}')
    return 2.0 / abs(2.0 - phi - math.sqrt(phi * phi - 4.0 * phi))


@dataclass(frozen=True)
class PsoSettings:
    """How a swarm searches; ``c1``/``c2`` of None take the variant's default (2, or 2.05 for
    constriction). ValueError names a bad value and what is allowed."""

    population: int = 20
    iterations: int = 50
    variant: str = 'gbest_iwm'
    c1: float = None
    c2: float = None
    lower: tuple = PAPER_LOWER
    upper: tuple = PAPER_UPPER
    iwm_average: bool = False
    inertia_start: float = 0.9
    inertia_end: float = 0.4
    velocity_clamp: float = 0.2
    boundary: str = 'clip'
    seed: int = None

    def __post_init__(self):
        if self.variant not in VARIANTS:
            raise ValueError(not_allowed('variant', self.variant, VARIANTS))
        if self.boundary not in BOUNDARIES:
            raise ValueError(not_allowed('boundary', self.boundary, BOUNDARIES))
        for name in ('population', 'iterations'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f'{name} = {value!r} must be a whole number >= 1')
        if self.seed is not None and (isinstance(self.seed, bool)
                                      or not isinstance(self.seed, int) or self.seed < 0):
            raise ValueError(f'seed = {self.seed!r} must be a whole number >= 0 or None')
        c = _DEFAULT_C[self.variant]
        object.__setattr__(self, 'c1', float(c if self.c1 is None else self.c1))
        object.__setattr__(self, 'c2', float(c if self.c2 is None else self.c2))
        object.__setattr__(self, 'lower', tuple(float(v) for v in self.lower))
        object.__setattr__(self, 'upper', tuple(float(v) for v in self.upper))
        numbers = {'c1': self.c1, 'c2': self.c2, 'inertia_start': self.inertia_start,
                   'inertia_end': self.inertia_end, 'velocity_clamp': self.velocity_clamp}
        for name, value in numbers.items():
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'{name} = {value!r} must be a finite number >= 0')
        if len(self.lower) != len(self.upper) or not self.lower:
            raise ValueError(f'lower {list(self.lower)} and upper {list(self.upper)} bounds must '
                             'have the same length >= 1')
        # the swarm's spreads and velocities are of upper - lower: it must be a double too
        if not all(math.isfinite(lo) and math.isfinite(hi) and lo < hi
                   and math.isfinite(hi - lo) for lo, hi in zip(self.lower, self.upper)):
            raise ValueError(f'bounds lower {list(self.lower)} .. upper {list(self.upper)} must '
                             'be finite with lower < upper and upper - lower finite in every '
                             'dimension')
        if self.variant == 'constriction':
            constriction_factor(self.c1, self.c2)

    @property
    def dimensions(self) -> int:
        return len(self.lower)


def _finite_costs(costs, population):
    costs = np.asarray(costs, dtype=float).reshape(-1)
    if costs.shape != (population,):
        raise ValueError(f'expected {population} costs, got {costs.size}')
    return np.where(np.isfinite(costs), costs, np.inf)  # NaN and -inf count as +inf too


@dataclass
class _State:
    iteration: int
    positions: np.ndarray
    velocities: np.ndarray
    pbest_positions: np.ndarray
    pbest_costs: np.ndarray
    gbest_position: np.ndarray
    gbest_cost: float
    history: list = field(default_factory=list)
    evaluations: int = 0


class ParticleSwarm:
    """An ask/tell particle swarm (see the module docstring)."""

    def __init__(self, settings: PsoSettings, initial=(), _state=None, _rng=None):
        self.settings = settings
        self._lower = np.array(settings.lower)
        self._upper = np.array(settings.upper)
        self._rng = _rng if _rng is not None else np.random.default_rng(settings.seed)
        if _state is None:
            n, d = settings.population, settings.dimensions
            positions = self._lower + self._rng.random((n, d)) * (self._upper - self._lower)
            initial = checked_initial(initial, settings)
            positions[:len(initial)] = initial  # known designs seed the first particles
            _state = _State(0, positions, np.zeros((n, d)), positions.copy(),
                            np.full(n, np.inf), positions[0].copy(), math.inf)
        self._s = _state

    @classmethod
    def problem(cls, settings: PsoSettings) -> str:
        return ''

    @classmethod
    def describe(cls, settings: PsoSettings) -> str:
        return f'{settings.variant} PSO'

    # ---- the loop ----------------------------------------------------------------------------

    @property
    def done(self) -> bool:
        """True once ``iterations`` swarms have been evaluated."""
        return self._s.iteration >= self.settings.iterations

    @property
    def iteration(self) -> int:
        """How many swarms have been evaluated."""
        return self._s.iteration

    def ask(self) -> np.ndarray:
        """The positions to evaluate next, ``(population, dimensions)`` (a copy)."""
        if self.done:
            raise RuntimeError(f'the swarm has done its {self.settings.iterations} iterations')
        return self._s.positions.copy()

    def tell(self, costs) -> None:
        """The costs of the positions ``ask`` gave (same order); updates the bests and the
        history, then moves the swarm (unless it is done)."""
        if self.done:
            raise RuntimeError(f'the swarm has done its {self.settings.iterations} iterations')
        s = self._s
        costs = _finite_costs(costs, self.settings.population)
        if self.settings.variant == 'gbest_iwm' and (costs < 0).any():
            raise ValueError(f'the Gbest inertia weight needs costs >= 0, got {costs.min()!r}')
        better = costs < s.pbest_costs
        s.pbest_costs = np.where(better, costs, s.pbest_costs)
        s.pbest_positions = np.where(better[:, None], s.positions, s.pbest_positions)
        best = int(np.argmin(s.pbest_costs))
        if s.pbest_costs[best] < s.gbest_cost:
            s.gbest_cost = float(s.pbest_costs[best])
            s.gbest_position = s.pbest_positions[best].copy()
        s.iteration += 1
        s.evaluations += costs.size
        s.history.append(s.gbest_cost)
        if not self.done:
            self._move()

    def _move(self):
        settings, s = self.settings, self._s
        n, d = s.positions.shape
        r1, r2 = self._rng.random((n, d)), self._rng.random((n, d))
        pull = settings.c1 * r1 * (s.pbest_positions - s.positions)
        if math.isfinite(s.gbest_cost):
            pull += settings.c2 * r2 * (s.gbest_position - s.positions)
        velocities = inertia_weight(settings, s) * s.velocities + pull
        if settings.variant == 'constriction':
            velocities *= constriction_factor(settings.c1, settings.c2)
        span = self._upper - self._lower
        if settings.velocity_clamp > 0:
            limit = settings.velocity_clamp * span
            velocities = np.clip(velocities, -limit, limit)
        positions, velocities = _kept_in(settings.boundary, s.positions + velocities,
                                          velocities, self._lower, self._upper)
        s.positions, s.velocities = positions, velocities

    # ---- results and checkpoints -------------------------------------------------------------

    @property
    def best_position(self) -> np.ndarray:
        return self._s.gbest_position.copy()

    @property
    def best_cost(self) -> float:
        return self._s.gbest_cost

    @property
    def elite(self) -> tuple:
        """``(positions (population, d), costs (population,))``: each particle's best."""
        return self._s.pbest_positions.copy(), self._s.pbest_costs.copy()

    @property
    def history(self) -> list:
        """The best cost after each iteration."""
        return list(self._s.history)

    @property
    def evaluations(self) -> int:
        return self._s.evaluations

    def state_dict(self) -> dict:
        """Everything needed to continue exactly (plain lists, numbers, strings: YAML/JSON)."""
        s = self._s
        return {'settings': asdict(self.settings),
                'rng': self._rng.bit_generator.state,
                'iteration': s.iteration, 'evaluations': s.evaluations,
                'positions': s.positions.tolist(), 'velocities': s.velocities.tolist(),
                'pbest_positions': s.pbest_positions.tolist(),
                'pbest_costs': [plain_cost(c) for c in s.pbest_costs],
                'gbest_position': s.gbest_position.tolist(), 'gbest_cost': plain_cost(s.gbest_cost),
                'history': [plain_cost(c) for c in s.history]}

    @classmethod
    def from_state_dict(cls, state: dict) -> 'ParticleSwarm':
        """The swarm ``state_dict`` saved; ValueError if it is not one."""
        try:
            settings = settings_from_dict(state['settings'])
            rng = np.random.default_rng()
            rng.bit_generator.state = state['rng']
            swarm_state = _State(
                int(state['iteration']), np.array(state['positions'], dtype=float),
                np.array(state['velocities'], dtype=float),
                np.array(state['pbest_positions'], dtype=float),
                np.array([float(c) for c in state['pbest_costs']]),
                np.array(state['gbest_position'], dtype=float), float(state['gbest_cost']),
                [float(c) for c in state['history']], int(state['evaluations']))
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as exc:
            raise ValueError(f'not a saved swarm state: {type(exc).__name__} {exc}') from None
        reason = _state_error(settings, swarm_state)
        if reason:
            raise ValueError(f'not a saved swarm state: {reason}')
        return cls(settings, _state=swarm_state, _rng=rng)


def inertia_weight(settings: PsoSettings, s: _State):
    """The inertia weight of the swarm's next move: linearly decreasing (``inertia``), 1
    (``constriction``: the factor scales the whole velocity), or the paper's Gbest IWM, per
    particle from its best cost's ratio to the swarm's (or from their mean)."""
    if settings.variant == 'inertia':
        fraction = (s.iteration - 1) / max(1, settings.iterations - 1)
        return settings.inertia_start + (settings.inertia_end - settings.inertia_start) \
            * fraction
    if settings.variant == 'constriction':
        return 1.0
    pbest = s.pbest_costs
    if settings.iwm_average:
        finite = pbest[np.isfinite(pbest)]
        mean = finite.mean() if finite.size else math.inf
        return 1.1 - _ratio(s.gbest_cost, np.array([mean]))[0]
    return (1.1 - _ratio(s.gbest_cost, pbest))[:, None]


def _kept_in(boundary: str, positions, velocities, lower, upper) -> tuple:
    """``(positions, velocities)`` after the move put back in ``[lower, upper]``: clipped, the
    velocity stopped (``clip``), or mirrored at the bound, the velocity turned (``reflect``)."""
    if boundary == 'clip':
        outside = (positions < lower) | (positions > upper)
        return np.clip(positions, lower, upper), np.where(outside, 0.0, velocities)
    below, above = positions < lower, positions > upper
    positions = np.where(below, 2 * lower - positions, positions)
    positions = np.where(above, 2 * upper - positions, positions)
    velocities = np.where(below | above, -velocities, velocities)
    return np.clip(positions, lower, upper), velocities  # a step of over a span


def _state_error(settings: PsoSettings, state: _State) -> str:
    """Why ``state`` cannot be a state of a swarm with ``settings`` ('' if it can): shapes,
    ranges and values as the swarm's own steps leave them."""
    shape = (settings.population, settings.dimensions)
    for name in ('positions', 'velocities', 'pbest_positions'):
        array = getattr(state, name)
        if array.shape != shape:
            return f'{name} has the shape {array.shape}, not {shape}'
        if not np.isfinite(array).all():
            return f'{name} holds values that are not finite'
    if state.gbest_position.shape != (settings.dimensions,) \
            or not np.isfinite(state.gbest_position).all():
        return f'gbest_position is not {settings.dimensions} finite numbers'
    if state.pbest_costs.shape != (settings.population,):
        return (f'pbest_costs has {state.pbest_costs.size} values, not one per particle '
                f'({settings.population})')
    costs = np.append(state.pbest_costs, [state.gbest_cost, *state.history])
    if np.isnan(costs).any():
        return 'a cost is NaN (a cost is a number, or inf)'
    if settings.variant == 'gbest_iwm' and (costs < 0.0).any():
        return 'a cost is negative (the Gbest inertia weight needs costs >= 0)'
    if not 0 <= state.iteration <= settings.iterations:
        return f'iteration {state.iteration} is outside 0..{settings.iterations}'
    if len(state.history) != state.iteration or state.evaluations < 0:
        return (f'history holds {len(state.history)} costs for iteration {state.iteration}, '
                f'evaluations {state.evaluations}')
    return ''


def _ratio(gbest_cost, pbest_costs):
    """f(gbest) / f(pbest_i) for costs >= 0: 0 where pbest is +inf, 1 where both are 0."""
    pbest_costs = np.asarray(pbest_costs, dtype=float)
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = np.where(np.isinf(pbest_costs), 0.0, gbest_cost / pbest_costs)
    return np.where(pbest_costs == 0.0, 1.0, ratio)
