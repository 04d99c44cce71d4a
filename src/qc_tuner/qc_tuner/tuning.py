"""A tuning: ``runs`` independent swarms searching gains, one batch of episodes per iteration,
a checkpoint after each, a progress line, and the result (ROS-free; the backend is a callable).

    tuning = Tuning(TuningSettings(...), evaluate, log=print, checkpoint='tune.ckpt.json')
    result = tuning.run()          # or Tuning.resume('tune.ckpt.json', evaluate)

``evaluate(jobs)`` takes a list of ``Job`` (a name and 4 gains) and returns their costs in the
same order (+inf for an unstable or diverged one): the objective's cost (``objectives.py``),
the mean over the tuning's roads. The runs advance together, so one iteration's
batch holds every run's swarm: the offline backend vectorises over it, the middleware backend
spreads it over its workers. Each run's seed is ``seed + run``; the episodes of a swarm are
deterministic, so a resumed tuning gives the identical result.
"""

from dataclasses import asdict, dataclass, field, replace
import json
import math
import os
import time

import numpy as np

from qc_controller.lqr import lqr_gains
from qc_model.choices import not_allowed
from qc_model.conventions import parse_convention
from qc_road.profiles import PROFILES
from qc_tuner.baselines import FITTED
from qc_tuner.episode_spec import EpisodeSpec
from qc_tuner.objectives import Objective
from qc_tuner.pso import ParticleSwarm, PsoSettings
from qc_tuner.search_space import DIMENSIONS, SEARCH_SPACES, gains_of, lqr_design_position

__all__ = ['CHECKPOINT_FORMAT', 'DESIGN_Q', 'DESIGN_R', 'Job', 'SEED_DESIGNS', 'Tuning',
           'TuningSettings']

CHECKPOINT_FORMAT = 'qc_tuner checkpoint 2'
SEED_DESIGNS = ('lqr', 'passive', 'skyhook', 'comfort_lqr')
"""Known designs that may seed the swarm's first particles: ``lqr`` (Q = DESIGN_Q I, R = DESIGN_R
in the tuning's state convention, the plain LQR the tuning must beat), ``passive`` (K = 0, in
the ``gains`` search space only), and the fitted ``skyhook`` (``gains`` only) and
``comfort_lqr`` (``gains`` on the deflection state, or ``comfort_lqr``): fitted to the tuning's
objective first (``qc_tuner.baselines``)."""
_SPACES_OF = {'lqr': ('gains', 'lqr_weights'), 'passive': ('gains',), 'skyhook': ('gains',),
              'comfort_lqr': ('gains', 'comfort_lqr')}
DESIGN_Q, DESIGN_R = 1000.0, 1e-4


@dataclass(frozen=True)
class Job:
    """One episode to score: its name (``r<run>_i<iteration>_p<particle>``) and gains."""

    name: str
    gains: tuple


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

    def __post_init__(self):
        object.__setattr__(self, 'roads', tuple(self.roads))
        object.__setattr__(self, 'seed_designs', tuple(self.seed_designs))
        for road in self.roads:
            if road not in PROFILES:
                raise ValueError(not_allowed('roads', road, PROFILES))
        if len(set(self.roads)) != len(self.roads):
            raise ValueError(f'roads = {list(self.roads)} names a road twice')
        for design in self.seed_designs:
            if design not in SEED_DESIGNS:
                raise ValueError(not_allowed('seed_designs', design, SEED_DESIGNS))
        for design in self.seed_designs:
            if self.search_space not in _SPACES_OF[design]:
                raise ValueError(f'seed_designs {design!r} is not a point of search_space '
                                 f'{self.search_space!r}; it is one of '
                                 + ', '.join(map(repr, _SPACES_OF[design])))
        if self.episode.state_convention != 'deflection' and (
                self.search_space == 'comfort_lqr' or 'comfort_lqr' in self.seed_designs):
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
        if self.search_space not in DIMENSIONS:
            raise ValueError(not_allowed('search_space', self.search_space, SEARCH_SPACES))
        expected = DIMENSIONS[self.search_space]
        if self.pso.dimensions != expected:
            raise ValueError(f'search_space {self.search_space!r} has {expected} dimensions; '
                             f'the bounds have {self.pso.dimensions}')

    def to_dict(self) -> dict:
        """Every setting, as plain values (the result's and checkpoint's ``settings``)."""
        pso = asdict(self.pso)
        pso['lower'], pso['upper'] = list(pso['lower']), list(pso['upper'])
        return {**self.episode.to_dict(), **pso, 'runs': self.runs,
                'search_space': self.search_space, **self.objective.to_dict(),
                'roads': [spec.road.profile for spec in self.road_specs()],
                'seed_designs': list(self.seed_designs)}

    def road_specs(self) -> list:
        """One EpisodeSpec per road the cost is the mean over (the episode's own road if
        ``roads`` is empty); each road takes the episode road's settings but its profile."""
        return [replace(self.episode, road=replace(self.episode.road, profile=name))
                for name in self.roads] or [self.episode]

    @property
    def fitted_seeds(self) -> tuple:
        """The seed designs that are fitted before the tuning (``qc_tuner.baselines``)."""
        return tuple(design for design in self.seed_designs if design in FITTED)

    def initial_positions(self, fitted: dict = None) -> list:
        """The positions of ``seed_designs`` in the search space; ``fitted``: the fits of
        ``fitted_seeds`` (``{name: fit}``)."""
        positions = []
        for design in self.seed_designs:
            if design in FITTED:
                fit = (fitted or {}).get(design)
                if fit is None:
                    raise ValueError(f'seed_designs {design!r} needs its fit')
                positions.append(list(fit['gains']) if self.search_space == 'gains' else
                                 [float(np.log10(v)) for v in fit['parameters'].values()])
            elif design == 'passive':
                positions.append([0.0] * 4)
            elif self.search_space == 'lqr_weights':
                positions.append(lqr_design_position(DESIGN_Q, DESIGN_R))
            else:
                positions.append(list(lqr_gains(self.episode.vehicle, [DESIGN_Q] * 4, DESIGN_R,
                                                parse_convention(
                                                    self.episode.state_convention))))
        return positions


class Tuning:
    """Runs the swarms of ``settings`` with ``evaluate`` (see the module docstring)."""

    def __init__(self, settings: TuningSettings, evaluate, log=print, checkpoint: str = '',
                 fitted: dict = None, initial=None, _swarms=None, _episodes=None,
                 _elapsed=0.0):
        self.settings = settings
        self.evaluate = evaluate
        self.log = log
        self.checkpoint = checkpoint
        self.swarms = _swarms or [
            ParticleSwarm(replace(settings.pso, seed=settings.pso.seed + run),
                          settings.initial_positions(fitted) if initial is None else initial)
            for run in range(settings.runs)]
        self.episodes = _episodes if _episodes is not None else []  # scored, in order
        self._elapsed = _elapsed  # wall time of the iterations before a resume [s]

    @classmethod
    def resume(cls, path: str, settings: TuningSettings, evaluate, log=print) -> 'Tuning':
        """The tuning saved in checkpoint ``path``; ValueError if it is unreadable or was made
        with other settings (the message names the first that differs)."""
        try:
            with open(path, encoding='utf-8') as f:
                saved = json.load(f)
            if saved.get('format') != CHECKPOINT_FORMAT:
                raise ValueError(f'format {saved.get("format")!r}, expected '
                                 f'{CHECKPOINT_FORMAT!r}')
            swarms = [ParticleSwarm.from_state_dict(s) for s in saved['swarms']]
        except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
            raise ValueError(f'cannot resume from checkpoint {path!r}: {exc}') from None
        ours = json.loads(json.dumps(settings.to_dict()))
        for name in sorted(set(ours) | set(saved['settings'])):
            if ours.get(name) != saved['settings'].get(name):
                raise ValueError(
                    f'checkpoint {path!r} was made with {name} = '
                    f'{saved["settings"].get(name)!r}, not {ours.get(name)!r}: resume with the '
                    'same settings, or start afresh without resume')
        return cls(settings, evaluate, log, path, None, None, swarms, saved['episodes'],
                   float(saved['elapsed']))

    @property
    def done(self) -> bool:
        return all(swarm.done for swarm in self.swarms)

    @property
    def iteration(self) -> int:
        return self.swarms[0].iteration

    def run(self) -> dict:
        """Iterate until every swarm is done; return the result (``result()``)."""
        while not self.done:
            self.step()
        return self.result()

    def step(self) -> None:
        """Evaluate one iteration of every swarm, move them, checkpoint, log a line."""
        started = time.monotonic()
        iteration = self.iteration
        positions = [swarm.ask() for swarm in self.swarms]
        jobs, costs, dispatched = [], {}, []
        for run, swarm_positions in enumerate(positions):
            gains = gains_of(self.settings.search_space, swarm_positions, self.settings.episode)
            for particle, row in enumerate(gains):
                job = Job(f'r{run}_i{iteration}_p{particle}', tuple(float(k) for k in row))
                jobs.append(job)
                if all(math.isfinite(k) for k in job.gains):
                    dispatched.append(job)
                else:  # no stabilising design: nothing to run
                    costs[job.name] = math.inf
        for job, cost in zip(dispatched, self.evaluate(dispatched)):
            costs[job.name] = float(cost)
        population = self.settings.pso.population
        for run, swarm in enumerate(self.swarms):
            swarm.tell([costs[job.name] for job in jobs[run * population:(run + 1) * population]])
        key = 'itse' if self.settings.objective.name == 'itse' else 'cost'
        self.episodes.extend({'name': job.name, 'gains': list(job.gains),
                              key: float(costs[job.name])} for job in jobs)
        seconds = time.monotonic() - started
        self._elapsed += seconds
        if self.checkpoint:
            self.save(self.checkpoint)
        self.log(self._progress_line(len(dispatched) * len(self.settings.road_specs()),
                                     seconds))

    def _progress_line(self, episodes: int, seconds: float) -> str:
        total = self.settings.pso.iterations
        best = self._best_run()
        rate = episodes / max(seconds, 1e-9)
        eta = (total - self.iteration) * self._elapsed / max(self.iteration, 1)
        what = 'ITSE' if self.settings.objective.name == 'itse' else 'cost'
        return (f'iteration {self.iteration}/{total}: best {what} {best.best_cost:.6g} '
                f'K = [{", ".join(f"{k:.6g}" for k in self._best_gains(best))}] | '
                f'{episodes} episodes in {seconds:.1f} s ({rate:.2f} episodes/s), '
                f'ETA {_duration(eta)}')

    def _best_run(self) -> ParticleSwarm:
        return min(self.swarms, key=lambda swarm: swarm.best_cost)

    def _best_gains(self, swarm) -> list:
        return [float(k) for k in gains_of(self.settings.search_space,
                                           swarm.best_position[None, :],
                                           self.settings.episode)[0]]

    def best_candidates(self, count: int) -> list:
        """Up to ``count`` distinct ``(gains, cost)`` of the lowest personal-best costs over
        every run, lowest first (finite costs only)."""
        rows = []
        for swarm in self.swarms:
            positions, costs = swarm.personal_bests
            gains = gains_of(self.settings.search_space, positions, self.settings.episode)
            rows.extend((tuple(float(k) for k in g), float(c)) for g, c in zip(gains, costs)
                        if math.isfinite(c) and all(math.isfinite(k) for k in g))
        chosen = {}
        for gains, cost in sorted(rows, key=lambda row: row[1]):
            chosen.setdefault(gains, cost)
        return list(chosen.items())[:count]

    def save(self, path: str) -> None:
        """Write the checkpoint atomically (a kill mid-write leaves the previous one)."""
        state = {'format': CHECKPOINT_FORMAT, 'settings': self.settings.to_dict(),
                 'swarms': [swarm.state_dict() for swarm in self.swarms],
                 'episodes': self.episodes, 'elapsed': self._elapsed}
        temporary = f'{path}.tmp'
        with open(temporary, 'w', encoding='utf-8') as f:
            json.dump(state, f)
        os.replace(temporary, path)

    def result(self) -> dict:
        """Best gains and ITSE over all runs, the convergence history (best ITSE after each
        iteration, over all runs), each run's own, every setting and every scored episode."""
        best = self._best_run()
        runs = [{'run': run, 'seed': swarm.settings.seed,
                 'best_gains': self._best_gains(swarm), 'best_position':
                 [float(v) for v in swarm.best_position], 'best_itse': float(swarm.best_cost),
                 'history': [float(c) for c in swarm.history]}
                for run, swarm in enumerate(self.swarms)]
        history = np.min([swarm.history for swarm in self.swarms], axis=0)
        itse = self.settings.objective.name == 'itse'
        return {'best_gains': self._best_gains(best), 'objective': self.settings.objective.name,
                'best_cost': float(best.best_cost),
                'best_itse': float(best.best_cost) if itse else None,
                'best_run': self.swarms.index(best), 'history': [float(c) for c in history],
                'seed': self.settings.pso.seed, 'settings': self.settings.to_dict(),
                'runs': runs, 'episodes_scored': len(self.episodes),
                'tuning_wall_time': round(self._elapsed, 3), 'episodes': self.episodes}


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f'{seconds // 3600} h {seconds % 3600 // 60} min'
    if seconds >= 60:
        return f'{seconds // 60} min {seconds % 60} s'
    return f'{seconds} s'
