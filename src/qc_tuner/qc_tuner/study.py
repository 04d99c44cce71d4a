"""The study: ``runs`` independent searches by one sampler (``qc_tuner.samplers``: the PSO,
CMA-ES, quasi-random), one batch of episodes per iteration: ask a batch of every run's sampler,
evaluate it, tell each its costs; a checkpoint after each (every sampler's state and the record),
a progress line, and the result (ROS-free; the backend is a callable).

    study = Study(TuningSettings(...), evaluate, log=print, checkpoint='tune.ckpt.json')
    result = study.run()           # or Study.resume('tune.ckpt.json', settings, evaluate)

``evaluate(jobs)`` takes a list of ``Job`` (a name and 4 gains, or with ``tune`` the
parameters to set on each node) and returns their costs in the same order (+inf for an
unstable or diverged one): the objective's cost (``objectives.py``), the mean over the
tuning's roads. The runs advance together, so one iteration's
batch holds every run's: the offline backend vectorises over it, the middleware backend
spreads it over its workers. Each run's seed is ``seed + run``; every sampler is deterministic
given its seed and the costs told, so a resumed study gives the identical result.
"""

from dataclasses import asdict, dataclass, field, replace
import json
import math
import time

import numpy as np

from qc_common.atomic_file import atomic_write
from qc_common.startup import input_file_problem
from qc_model.choices import not_allowed
from qc_road.profiles import PROFILES
from qc_tuner.baselines import FITTED
from qc_tuner.cars import car_spec
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.objectives import Objective
from qc_tuner.parameter_space import ParameterSpace
from qc_tuner.samplers import SAMPLERS, sampler_class
from qc_tuner.samplers.pso import PsoSettings
from qc_tuner.spaces import SPACES, space_named
from qc_tuner.spaces.tune import TuneSpace

__all__ = ['CHECKPOINT_FORMAT', 'Job', 'REFINE_SPAN', 'refine', 'SEED_DESIGNS', 'TUNE', 'Study',
           'TuningSettings', 'read_checkpoint']

TUNE = 'tune'
"""The ``search_space`` of a tuning of node parameters (the tuner's ``tune``)."""

CHECKPOINT_FORMAT = 'qc_tuner checkpoint 3'
MAX_CHECKPOINT_BYTES = 256 * 2 ** 20
"""Largest checkpoint read (20 runs x 20 particles x 50 iterations write about 3 MB)."""
REFINE_SPAN = 0.01
"""The refinement's box: the best position +- max(|position|, this share of the range)."""


SEED_DESIGNS = ('lqr', 'passive', 'skyhook', 'comfort_lqr', 'preview_lq', 'discrete_comfort_lqr',
                'fixed_damping', 'groundhook', 'hybrid', 'skyhook_passive')
"""Known designs that may seed the sampler's first candidates: ``lqr`` (Q = DESIGN_Q I,
R = DESIGN_R of ``qc_tuner.baselines.plain_lqr`` in the tuning's state convention, the plain LQR the
tuning must beat), ``passive`` (K = 0), and the fitted ``skyhook``, ``comfort_lqr`` and (of
``ride_weights``) ``preview_lq`` and ``discrete_comfort_lqr``, and the semi-active dampers
(``qc_tuner.baselines.semi_active``): fitted to the tuning's objective
first (``qc_tuner.baselines``). Each space says which it holds (``SearchSpace.seeds``)."""


@dataclass(frozen=True)
class Job:
    """One episode to score: its name (``r<run>_i<iteration>_p<particle>``) and gains, or,
    when the tuning tunes node parameters (``tune``), no gains but ``parameters``: ``{node:
    {parameter: value}}`` (``ParameterSpace.requests``)."""

    name: str
    gains: tuple
    parameters: dict = None


@dataclass(frozen=True)
class TuningSettings:
    """Everything that decides a tuning's result (not where or how fast it runs)."""

    episode: EpisodeSpec = field(default_factory=EpisodeSpec)
    pso: PsoSettings = field(default_factory=lambda: PsoSettings(seed=1))
    runs: int = 1
    search_space: str = 'gains'
    objective: Objective = field(default_factory=Objective)
    roads: tuple = ()           # profile names, each with the episode road's settings
    seed_designs: tuple = ()    # SEED_DESIGNS
    parameter_space: ParameterSpace = None  # ``tune``: node parameters instead of gains
    seed_parameters: tuple = ()  # with ``tune``: one value per entry, one particle's start
    sampler: str = 'pso'        # ``qc_tuner.samplers.SAMPLERS``; ``pso`` holds its coefficients
    cars: tuple = ()            # ``qc_tuner.cars.parse_car`` of each; (): the episode's car

    def __post_init__(self):
        if self.sampler not in SAMPLERS:
            raise ValueError(not_allowed('sampler', self.sampler, tuple(SAMPLERS)))
        reason = sampler_class(self.sampler).problem(self.pso)
        if reason:
            raise ValueError(reason)
        object.__setattr__(self, 'roads', tuple(self.roads))
        object.__setattr__(self, 'cars', tuple(tuple(car) for car in self.cars))
        if len(set(self.cars)) != len(self.cars):
            raise ValueError('cars names the same car twice')
        self.car_specs()  # names a value a car cannot take
        object.__setattr__(self, 'seed_designs', tuple(self.seed_designs))
        for road in self.roads:
            if road not in PROFILES:
                raise ValueError(not_allowed('roads', road, PROFILES))
        if len(set(self.roads)) != len(self.roads):
            raise ValueError(f'roads = {list(self.roads)} names a road twice')
        for design in self.seed_designs:
            if design not in SEED_DESIGNS:
                raise ValueError(not_allowed('seed_designs', design, SEED_DESIGNS))
        if self.parameter_space is None:
            self._check_gain_space()
        if self.episode.state_convention != 'deflection' and (
                self.space.needs_deflection or 'comfort_lqr' in self.seed_designs):
            raise ValueError("the comfort LQR feeds back the tyre deflection: search_space or "
                             "seed_designs 'comfort_lqr' needs state_convention 'deflection', "
                             f'not {self.episode.state_convention!r}')
        if len(self.seed_designs) > self.pso.population:
            raise ValueError(f'seed_designs = {list(self.seed_designs)} are more than the '
                             f'{self.pso.population} particles')
        if isinstance(self.runs, bool) or not isinstance(self.runs, int) or self.runs < 1:
            raise ValueError(f'runs = {self.runs!r} must be a whole number >= 1')
        if self.pso.seed is None:
            raise ValueError('a tuning needs a seed (so its result can be reproduced)')
        if self.parameter_space is not None:
            self._check_parameter_space()
            return
        if self.seed_parameters:
            raise ValueError('seed_parameters start a particle of a tune search; without tune '
                             'seed the swarm with seed_designs')
        expected = self.space.dimensions
        if self.pso.dimensions != expected:
            raise ValueError(f'search_space {self.search_space!r} has {expected} dimensions; '
                             f'the bounds have {self.pso.dimensions}')

    def _check_gain_space(self):
        space = space_named(self.search_space)
        for design in self.seed_designs:
            if design not in space.seeds:
                raise ValueError(f'seed_designs {design!r} is not a point of search_space '
                                 f'{self.search_space!r}; it is one of ' + ', '.join(
                                     repr(name) for name, other in SPACES.items()
                                     if design in other.seeds))

    def _check_parameter_space(self):
        space = self.parameter_space
        if self.search_space != TUNE:
            raise ValueError(f'tune and search_space are exclusive: search_space is '
                             f'{self.search_space!r}')
        if self.seed_designs:
            raise ValueError(f'seed_designs = {list(self.seed_designs)} are gains; a tune '
                             'search starts from seed_parameters')
        if self.pso.dimensions != space.dimensions:
            raise ValueError(f'tune has {space.dimensions} entries; the bounds have '
                             f'{self.pso.dimensions}')
        if self.seed_parameters:
            space.position_of(self.seed_parameters)  # names a bad value

    def to_dict(self) -> dict:
        """Every setting, as plain values (the result's and checkpoint's ``settings``)."""
        pso = asdict(self.pso)
        pso['lower'], pso['upper'] = list(pso['lower']), list(pso['upper'])
        tuned = {} if self.parameter_space is None else {
            **self.parameter_space.to_dict(), 'seed_parameters': list(self.seed_parameters)}
        return {**self.episode.to_dict(), 'sampler': self.sampler, **pso, 'runs': self.runs,
                'search_space': self.search_space, **self.objective.to_dict(),
                'roads': list(self.roads) or [self.episode.road.profile],
                'seed_designs': list(self.seed_designs), **tuned,
                'cars': {spec.car: dict(car) for spec, car in zip(self.car_specs(), self.cars)}}

    def car_specs(self) -> list:
        """The episode on each of ``cars`` (named ``car0``, ``car1``, ...), or the episode
        alone without ``cars``."""
        return [car_spec(self.episode, car, f'car{i}') for i, car in enumerate(self.cars)] \
            or [self.episode]

    def road_specs(self) -> list:
        """One EpisodeSpec per car and road a candidate is scored on (``Objective.combined``
        makes one cost of theirs; ``EpisodeSpec.label`` names each): each of ``car_specs`` on
        each of ``roads`` (the episode's own road if empty), with the episode road's settings
        but its profile."""
        return [replace(car, road=replace(car.road, profile=name))
                for car in self.car_specs() for name in self.roads] or self.car_specs()

    @property
    def space(self):
        """The ``SearchSpace`` searched (``qc_tuner.spaces``)."""
        if self.parameter_space is not None:
            return TuneSpace(self.parameter_space)
        return space_named(self.search_space)

    def describe_search(self) -> str:
        """The sampler as the log names it, with the budget: '<sampler>: R run(s) x I
        iterations x P candidates = N candidates'."""
        pso = self.pso
        return (f'{sampler_class(self.sampler).describe(pso)}: {self.runs} run(s) x '
                f'{pso.iterations} iterations x {pso.population} candidates = '
                f'{self.runs * pso.iterations * pso.population} candidates')

    @property
    def fitted_seeds(self) -> tuple:
        """The seed designs that are fitted before the tuning (``qc_tuner.baselines``)."""
        return tuple(design for design in self.seed_designs if design in FITTED)

    def initial_positions(self, fitted: dict = None) -> list:
        """The positions of ``seed_designs`` in the search space; ``fitted``: the fits of
        ``fitted_seeds`` (``{name: fit}``); with ``tune``, that of ``seed_parameters``."""
        if self.parameter_space is not None:
            return [self.parameter_space.position_of(self.seed_parameters)] \
                if self.seed_parameters else []
        positions = []
        for design in self.seed_designs:
            fit = (fitted or {}).get(design)
            if design in FITTED and fit is None:
                raise ValueError(f'seed_designs {design!r} needs its fit')
            positions.append(self.space.seed_position(design, self.episode, fit))
        return positions


def read_checkpoint(path: str, settings: TuningSettings):
    """``(samplers, episodes, elapsed [s])`` of checkpoint ``path``, checked against its schema
    and against ``settings``; ValueError naming the first thing wrong (an unreadable file, a
    missing or mistyped field, a shape, a range, a setting that differs)."""
    try:
        problem = input_file_problem(path, MAX_CHECKPOINT_BYTES)
        if problem:
            raise ValueError(f'it {problem}')
        with open(path, encoding='utf-8') as f:
            saved = json.load(f)
    except (OSError, ValueError, RecursionError) as exc:  # JSON and UTF-8 errors are ValueErrors
        raise ValueError(f'cannot resume from checkpoint {path!r}: {exc}') from None
    reason = _checkpoint_error(saved, settings)
    if reason:
        raise ValueError(f'cannot resume from checkpoint {path!r}: {reason}')
    try:
        kind = sampler_class(settings.sampler)
        samplers = [kind.from_state_dict(state) for state in saved['samplers']]
    except ValueError as exc:
        raise ValueError(f'cannot resume from checkpoint {path!r}: {exc}') from None
    for run, sampler in enumerate(samplers):
        if sampler.settings != replace(settings.pso, seed=settings.pso.seed + run):
            raise ValueError(f'cannot resume from checkpoint {path!r}: run {run}\'s sampler was '
                             'saved with other search settings than its tuning\'s')
        if sampler.iteration != samplers[0].iteration:
            raise ValueError(f'cannot resume from checkpoint {path!r}: its runs are at '
                             'different iterations')
    done = settings.runs * settings.pso.population * samplers[0].iteration  # one per candidate
    if len(saved['episodes']) != done:
        raise ValueError(f'cannot resume from checkpoint {path!r}: it lists '
                         f'{len(saved["episodes"])} scored candidates, not the {done} its '
                         f'{samplers[0].iteration} iterations scored')
    return samplers, saved['episodes'], float(saved['elapsed'])


def _checkpoint_error(saved, settings) -> str:
    """Why ``saved`` (a checkpoint's JSON) is not a checkpoint of a tuning with ``settings``."""
    if not isinstance(saved, dict):
        return f'it holds a JSON {type(saved).__name__}, not an object'
    if saved.get('format') != CHECKPOINT_FORMAT:
        return f'format {saved.get("format")!r}, expected {CHECKPOINT_FORMAT!r}'
    kinds = {'settings': dict, 'samplers': list, 'episodes': list, 'elapsed': (int, float)}
    for name, kind in kinds.items():
        if not isinstance(saved.get(name), kind) or isinstance(saved.get(name), bool):
            return f'{name} is {saved.get(name)!r:.60}, not a JSON {_kind_name(kind)}'
    if not (math.isfinite(saved['elapsed']) and saved['elapsed'] >= 0):
        return f'elapsed = {saved["elapsed"]!r} must be a number of seconds >= 0'
    ours = json.loads(json.dumps(settings.to_dict()))
    for name in sorted(set(ours) | set(saved['settings'])):
        if ours.get(name) != saved['settings'].get(name):
            return (f'it was made with {name} = {saved["settings"].get(name)!r}, not '
                    f'{ours.get(name)!r}: resume with the same settings, or start afresh '
                    'without resume')
    if len(saved['samplers']) != settings.runs or not all(isinstance(s, dict)
                                                          for s in saved['samplers']):
        return (f'it holds {len(saved["samplers"])} sampler states, not one per run '
                f'({settings.runs})')
    point = settings.space.record_key
    size = 4 if settings.parameter_space is None else settings.parameter_space.dimensions
    for i, episode in enumerate(saved['episodes']):
        if not (isinstance(episode, dict) and isinstance(episode.get('name'), str)
                and isinstance(episode.get(point), list) and len(episode[point]) == size
                and all(isinstance(k, (int, float)) for k in episode[point])
                and any(isinstance(episode.get(key), (int, float)) for key in ('itse', 'cost'))):
            return (f'episodes[{i}] = {episode!r:.80} is not a scored candidate (name, '
                    f'{size} {point}, itse or cost)')
    return ''


def _kind_name(kind) -> str:
    return {dict: 'object', list: 'array'}.get(kind, 'number')


class Study:
    """Runs the samplers of ``settings`` with ``evaluate`` (see the module docstring)."""

    def __init__(self, settings: TuningSettings, evaluate, log=print, checkpoint: str = '',
                 fitted: dict = None, initial=None, _samplers=None, _episodes=None,
                 _elapsed=0.0):
        self.settings = settings
        self.space = settings.space
        self.evaluate = evaluate
        self.log = log
        self.checkpoint = checkpoint
        kind = sampler_class(settings.sampler)
        start = settings.initial_positions(fitted) if initial is None else initial
        self.samplers = _samplers or [
            kind(replace(settings.pso, seed=settings.pso.seed + run), start)
            for run in range(settings.runs)]
        self.episodes = _episodes if _episodes is not None else []  # scored, in order
        self._elapsed = _elapsed  # wall time of the iterations before a resume [s]

    @classmethod
    def resume(cls, path: str, settings: TuningSettings, evaluate, log=print) -> 'Study':
        """The tuning saved in checkpoint ``path``; ValueError if it is not one of a tuning with
        these settings (``read_checkpoint``)."""
        samplers, episodes, elapsed = read_checkpoint(path, settings)
        return cls(settings, evaluate, log, path, None, None, samplers, episodes, elapsed)

    @property
    def done(self) -> bool:
        return all(sampler.done for sampler in self.samplers)

    @property
    def iteration(self) -> int:
        return self.samplers[0].iteration

    def run(self) -> dict:
        """Iterate until every sampler is done; return the result (``result()``)."""
        while not self.done:
            self.step()
        return self.result()

    def step(self) -> None:
        """Evaluate one iteration of every sampler, move them, checkpoint, log a line."""
        started = time.monotonic()
        iteration = self.iteration
        positions = [sampler.ask() for sampler in self.samplers]
        jobs, costs, dispatched, points = [], {}, [], []
        for run, batch in enumerate(positions):
            for particle, (job, point) in enumerate(self._jobs(batch)):
                job = replace(job, name=f'r{run}_i{iteration}_p{particle}')
                jobs.append(job)
                points.append(point)
                if all(math.isfinite(k) for k in job.gains):
                    dispatched.append(job)
                else:  # no stabilising design: nothing to run
                    costs[job.name] = math.inf
        for job, cost in zip(dispatched, self.evaluate(dispatched)):
            costs[job.name] = float(cost)
        start = 0
        for sampler, batch in zip(self.samplers, positions):
            sampler.tell([costs[job.name] for job in jobs[start:start + len(batch)]])
            start += len(batch)
        key = 'itse' if self.settings.objective.name == 'itse' else 'cost'
        point = self.space.record_key
        self.episodes.extend({'name': job.name, point: list(values),
                              key: float(costs[job.name])} for job, values in zip(jobs, points))
        seconds = time.monotonic() - started
        self._elapsed += seconds
        if self.checkpoint:
            self.save(self.checkpoint)
        self.log(self._progress_line(len(dispatched) * len(self.settings.road_specs()),
                                     seconds))

    def _jobs(self, positions) -> list:
        """``(Job, its point for the record)`` of each of one sampler's ``positions``, unnamed:
        gains (NaN where no design stabilises), or with ``tune`` the parameters to set."""
        return [(Job('', candidate.gains, candidate.parameters), candidate.point)
                for candidate in self.space.candidates(positions, self.settings.episode)]

    def _progress_line(self, episodes: int, seconds: float) -> str:
        total = self.settings.pso.iterations
        best = self._best_run()
        rate = episodes / max(seconds, 1e-9)
        eta = (total - self.iteration) * self._elapsed / max(self.iteration, 1)
        what = 'ITSE' if self.settings.objective.name == 'itse' else 'cost'
        point = self.space.describe(best.best_position, self.settings.episode)
        return (f'iteration {self.iteration}/{total}: best {what} {best.best_cost:.6g} '
                f'{point} | '
                f'{episodes} episodes in {seconds:.1f} s ({rate:.2f} episodes/s), '
                f'ETA {_duration(eta)}')

    def _best_run(self):
        return min(self.samplers, key=lambda sampler: sampler.best_cost)

    def _best_gains(self, sampler) -> list:
        return self.space.best_gains(sampler.best_position, self.settings.episode)

    def best_candidates(self, count: int) -> list:
        """Up to ``count`` distinct ``(gains, cost)`` of the lowest costs of every run's
        ``elite`` (the PSO's personal bests), lowest first (finite costs only)."""
        rows = []
        for sampler in self.samplers:
            positions, costs = sampler.elite
            gains = self.space.gains(positions, self.settings.episode)
            rows.extend((tuple(float(k) for k in g), float(c)) for g, c in zip(gains, costs)
                        if math.isfinite(c) and all(math.isfinite(k) for k in g))
        chosen = {}
        for gains, cost in sorted(rows, key=lambda row: row[1]):
            chosen.setdefault(gains, cost)
        return list(chosen.items())[:count]

    def save(self, path: str) -> None:
        """Write the checkpoint atomically (a kill or a failed write leaves the previous one;
        ``WriteFailed`` names the failure)."""
        state = {'format': CHECKPOINT_FORMAT, 'settings': self.settings.to_dict(),
                 'samplers': [sampler.state_dict() for sampler in self.samplers],
                 'episodes': self.episodes, 'elapsed': self._elapsed}
        with atomic_write(path) as f:
            json.dump(state, f)

    def result(self) -> dict:
        """Best gains and ITSE over all runs, the convergence history (best ITSE after each
        iteration, over all runs), each run's own, every setting and every scored episode."""
        best = self._best_run()
        space = self.settings.parameter_space
        described = self.space.best_parameters(best.best_position)
        tuned = {} if described is None else {'best_parameters': described}
        if space is not None:
            tuned.update({'best_values': space.values_of(best.best_position),
                          'start_values': space.base_values()})
        runs = [{'run': run, 'seed': sampler.settings.seed,
                 'best_gains': self._best_gains(sampler), 'best_position':
                 [float(v) for v in sampler.best_position],
                 'best_itse': float(sampler.best_cost),
                 'history': [float(c) for c in sampler.history]}
                for run, sampler in enumerate(self.samplers)]
        history = np.min([sampler.history for sampler in self.samplers], axis=0)
        itse = self.settings.objective.name == 'itse'
        return {'best_gains': self._best_gains(best), 'objective': self.settings.objective.name,
                'sampler': self.settings.sampler,
                'best_cost': float(best.best_cost),
                'best_itse': float(best.best_cost) if itse else None,
                'best_run': self.samplers.index(best), 'history': [float(c) for c in history],
                'seed': self.settings.pso.seed, 'settings': self.settings.to_dict(),
                'runs': runs,
                'episodes_scored': len(self.episodes) * len(self.settings.road_specs()),
                'tuning_wall_time': round(self._elapsed, 3), 'episodes': self.episodes,
                **tuned}


def refine(settings, evaluate, tuning, iterations, log) -> Study:
    """A second search (the same sampler) in a box around the first one's best
    (``REFINE_SPAN``), seeded with it: the first searches the whole space, this one the
    neighbourhood it found."""
    best = min(tuning.samplers, key=lambda sampler: sampler.best_cost).best_position
    lower, upper = np.array(settings.pso.lower), np.array(settings.pso.upper)
    span = np.maximum(np.abs(best), REFINE_SPAN * (upper - lower))
    box = (tuple(np.maximum(lower, best - span)), tuple(np.minimum(upper, best + span)))
    refined = replace(settings, runs=1, pso=replace(settings.pso, iterations=iterations,
                                                      lower=box[0], upper=box[1]))
    log(f'refining around the best: {iterations} iterations in '
        f'[{", ".join(f"{v:.4g}" for v in box[0])}] .. '
        f'[{", ".join(f"{v:.4g}" for v in box[1])}]')
    refinement = Study(refined, evaluate, log, initial=[list(best)])
    refinement.run()
    return refinement


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f'{seconds // 3600} h {seconds % 3600 // 60} min'
    if seconds >= 60:
        return f'{seconds // 60} min {seconds % 60} s'
    return f'{seconds} s'
