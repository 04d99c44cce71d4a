"""The offline backend: tuning episodes evaluated in-process, vectorised over many gains.

It runs what the plant and controller do over the middleware, step for step: the plant's exact
step (``qc_model.discretize``, force held, road linear between samples; with the plant's
actuator limit, lag or wheel lift-off, ``qc_model.exact_step.ExactStep.step_many``, and with
its semi-active damper ``qc_model.damped_step.DampedStep.step_many_damped``: the plant's own
numerics), the road sampled at the same stamps, ``u = -K x`` in the chosen state
convention, and the episode ended as diverged when a state leaves the divergence limit. Sensor
noise and the Kalman filter are the nodes' alone: such a car needs the middleware. The ITSE
then comes from the same ``qc_analysis.itse`` the middleware backend uses, so the two agree to
rounding (the tests hold them to 1e-9).
"""

from dataclasses import dataclass, replace

import numpy as np

from qc_analysis.itse import error_signal, itse
from qc_controller.damper_laws import switched_damping
from qc_model.damped_step import make_step
from qc_model.discretize import discretize
from qc_model.model import quarter_car
from qc_tuner.baselines.passive import is_plain_car
from qc_tuner.episode_spec import EpisodeSpec, RealisticSettings
from qc_tuner.linear_law import LinearLaw
from qc_tuner.objectives import episode_metrics

__all__ = ['OfflineEpisodes', 'design_costs', 'design_metrics', 'law_metrics',
           'modelled_offline', 'offline_costs', 'offline_design_cost', 'offline_episode_metrics',
           'offline_itse', 'offline_metrics', 'passive_metrics', 'simulate', 'simulate_law']


def modelled_offline(spec: EpisodeSpec) -> bool:
    """True if the offline backend runs ``spec``'s car as the plant does: any actuator and
    tyre options, but no sensor noise and the exact state (no estimator)."""
    return spec.realistic.modelled_offline


@dataclass(frozen=True)
class OfflineEpisodes:
    """Episodes of many gains at once; states are ``(n, 4, p)``: step, [z1, z1', z2, z2'],
    gains row."""

    time: np.ndarray         # (n,) sim time of each state [s]
    road_height: np.ndarray  # (n,) [m]
    road_rate: np.ndarray    # (n,) [m/s]
    states: np.ndarray       # (n, 4, p)
    force: np.ndarray        # (n, p) the controller's answer to each state [N]
    diverged: np.ndarray     # (p,) bool: the plant would end these early as diverged

    def signal(self, name: str) -> np.ndarray:
        """Error signal ``name`` (``qc_analysis.itse``), ``(n, p)``."""
        s = self.states
        return error_signal(name, s[:, 0], s[:, 2], self.road_height[:, None], s[:, 1])


def simulate(spec: EpisodeSpec, gains) -> OfflineEpisodes:
    """Run the episode ``spec`` for each row of ``gains`` ``(p, 4)`` (ValueError for a car
    ``modelled_offline`` says it cannot run)."""
    return simulate_law(spec, LinearLaw.of_gains(spec, gains))


def simulate_law(spec: EpisodeSpec, law: LinearLaw) -> OfflineEpisodes:
    """Run the episode ``spec`` under each of the ``law``'s laws."""
    if not modelled_offline(spec):
        raise ValueError('the offline backend runs the car on its exact state without sensor '
                         f'noise, not {spec.realistic}')
    time = np.arange(spec.steps + 1) * spec.dt_ns * 1e-9  # the stamps, as the nodes take them
    road_height, road_rate = spec.road.sample(time)
    run = _ideal_episodes if not spec.realistic.actuator.enabled else _actuator_episodes
    states, forces = run(spec, law, road_height)
    with np.errstate(over='ignore', invalid='ignore'):
        peak = np.abs(states).max(axis=(0, 1))
    return OfflineEpisodes(time, road_height, road_rate, states, forces,
                           ~(peak <= spec.divergence_limit))  # NaN counts as diverged


def _ideal_episodes(spec, law, road_height):
    """States ``(n, 4, p)`` and forces ``(n, p)`` of the ideal car (the plant's plain step)."""
    step = discretize(quarter_car(spec.vehicle), spec.dt_ns * 1e-9)
    phi, force_column = step.phi, step.gamma[:, :1]
    road_terms = (np.multiply.outer(road_height[:-1], step.gamma[:, 1])
                  + np.multiply.outer(road_height[1:], step.gamma[:, 2]))[:, :, None]
    # Column-per-episode layout: one small matrix product and a few row operations per step
    # whatever the number of episodes (a Python loop over steps is unavoidable: each needs the
    # last).
    state_gains, road_gain, feedforward = law.state_gains, law.road_gain, law.feedforward
    p = len(law)
    states = np.zeros((spec.steps + 1, 4, p))
    forces = np.empty((spec.steps + 1, p))
    products, push = np.empty((4, p)), np.empty((4, p))
    with np.errstate(over='ignore', invalid='ignore'):
        for k in range(spec.steps + 1):
            x, force = states[k], forces[k]
            np.multiply(state_gains, x, out=products)
            np.add.reduce(products, axis=0, out=force)
            np.subtract(road_gain * road_height[k], force, out=force)
            if feedforward is not None:
                force -= feedforward[k]
            if k == spec.steps:  # the controller answers the last state too
                break
            following = states[k + 1]
            np.matmul(phi, x, out=following)
            np.multiply(force_column, force, out=push)
            following += push
            following += road_terms[k]
    return states, forces


def _actuator_episodes(spec, law, road_height):
    """The same with the plant's force limit, lag and lift-off (``ExactStep.step_many``), or its
    semi-active damper (``DampedStep.step_many_damped``), the switching laws answered on the
    body's accelerations as ``sensors`` reads them."""
    stepper = make_step(quarter_car(spec.vehicle), spec.vehicle, spec.dt_ns * 1e-9,
                        spec.realistic.actuator)
    state_gains, road_gain, feedforward = law.state_gains, law.road_gain, law.feedforward
    applied_gain = law.applied_gain
    p = len(law)
    states = np.zeros((spec.steps + 1, 4, p))
    forces = np.empty((spec.steps + 1, p))
    applied, damping, body = np.zeros(p), None, np.zeros(p)
    semi_active = spec.realistic.actuator.semi_active
    switched = [i for i, design in enumerate(law.switching or ()) if design is not None]
    with np.errstate(over='ignore', invalid='ignore'):
        for k in range(spec.steps + 1):
            forces[k] = (road_gain * road_height[k] - np.sum(state_gains * states[k], axis=0)
                         - applied_gain * applied)
            if feedforward is not None:
                forces[k] -= feedforward[k]
            if switched:
                forces[k, switched] = _switched_forces(
                    [law.switching[i] for i in switched], states[k][:, switched], body[switched],
                    spec.realistic.actuator.damping_range)
            if k == spec.steps:
                break
            if semi_active:
                following, applied, damping, body = stepper.step_many_damped(
                    states[k], damping, forces[k], road_height[k], road_height[k + 1])
            else:
                following, applied = stepper.step_many(states[k], applied, forces[k],
                                                       road_height[k], road_height[k + 1])
            # a diverged episode is over (the plant ends it): no more lift-off steps for it
            following[:, ~(np.abs(following).max(axis=0) <= spec.divergence_limit)] = np.nan
            states[k + 1] = following
    return states, forces


def _switched_forces(designs, x, body_acceleration, damping_range):
    """The forces the switching laws ``designs`` (``DamperLawDesign``) ask for in the states
    ``x`` ``(4, q)``, given the body's accelerations just before them ``(q,)``."""
    rate, travel_rate = x[1], x[1] - x[3]
    add = np.array([design.law == 'add' for design in designs])
    crossover = np.array([design.crossover for design in designs])
    damping = np.where(add, switched_damping('add', rate, body_acceleration, travel_rate,
                                             damping_range),
                       switched_damping('sh_add', rate, body_acceleration, travel_rate,
                                        damping_range, crossover))
    return -damping * travel_rate


CHUNK = 400
"""Episodes simulated together at most: more no longer fit the caches and run slower."""


def offline_metrics(spec: EpisodeSpec, gains) -> dict:
    """``qc_tuner.objectives.episode_metrics`` of the episode for each row of ``gains``
    ``(p, 4)``: ``{name: (p,)}``, and ``diverged`` ``(p,)`` (their metrics are +inf)."""
    gains = np.asarray(gains, dtype=float).reshape(-1, 4)
    parts = [law_metrics(spec, LinearLaw.of_gains(spec, gains[start:start + CHUNK]))
             for start in range(0, len(gains), CHUNK)]
    if not parts:
        return {}
    return {name: np.concatenate([part[name] for part in parts]) for name in parts[0]}


def law_metrics(spec: EpisodeSpec, law: LinearLaw) -> dict:
    """``offline_metrics`` of the episode under each of ``law``'s laws."""
    episodes = simulate_law(spec, law)
    s = episodes.states
    zr = np.broadcast_to(episodes.road_height[:, None], s[:, 0].shape)
    rate = np.broadcast_to(episodes.road_rate[:, None], s[:, 0].shape)
    metrics = episode_metrics(spec.vehicle, spec.itse_signal, episodes.time,
                              np.stack([s[:, 0], s[:, 2], zr], axis=1),
                              np.stack([s[:, 1], s[:, 3], rate], axis=1), episodes.force,
                              spec.realistic.actuator)
    metrics = {name: np.where(episodes.diverged, np.inf, value)
               for name, value in metrics.items()}
    metrics['diverged'] = episodes.diverged
    return metrics


def offline_episode_metrics(spec: EpisodeSpec, gains) -> dict:
    """``offline_metrics`` of one episode with ``gains`` (4,), as floats."""
    metrics = offline_metrics(spec, [gains])
    return {name: float(values[0]) for name, values in metrics.items() if name != 'diverged'}


def offline_costs(spec: EpisodeSpec, objective, gains, passive=None) -> np.ndarray:
    """``objective``'s cost (``qc_tuner.objectives.Objective``) of the episode for each row of
    ``gains`` ``(p, 4)``; ``passive``: the passive car's metrics on this road (for ``ride``)."""
    gains = np.asarray(gains, dtype=float).reshape(-1, 4)
    if len(gains) == 0:
        return np.empty(0)
    return np.asarray(objective.cost(offline_metrics(spec, gains), passive), dtype=float)


def offline_itse(spec: EpisodeSpec, gains) -> np.ndarray:
    """ITSE of the episode for each row of ``gains`` ``(p, 4)``; +inf where it diverges."""
    gains = np.asarray(gains, dtype=float).reshape(-1, 4)
    costs = []
    for start in range(0, len(gains), CHUNK):
        episodes = simulate(spec, gains[start:start + CHUNK])
        with np.errstate(over='ignore', invalid='ignore'):
            cost = itse(episodes.time, episodes.signal(spec.itse_signal), axis=0)
        costs.append(np.where(episodes.diverged, np.inf, cost))
    return np.concatenate(costs) if costs else np.empty(0)


def passive_metrics(spec) -> dict:
    """The passive car's metrics on ``spec``'s road and car (the ride objective's normaliser),
    computed offline: with no force the actuator, the sensors and the estimator change
    nothing, and a wheel that can lift off is modelled as the plant does, so the passive car
    scores exactly 1 on every road."""
    car = RealisticSettings(spec.realistic.actuator.plain_car())
    return offline_episode_metrics(replace(spec, realistic=car), [0.0] * 4)


def offline_design_cost(specs, objective, passive: dict):
    """``design_cost(designs)``: the tuning's cost (limits included, combined over the cars and
    roads of ``specs``) of each ``(gains, state_convention)`` or law design of ``designs``,
    computed offline (``passive``: ``{label: metrics}``), for the fits and the offline
    backend."""
    def design_cost(designs):
        designs = list(designs)
        return objective.combined({spec.label: design_costs(
            spec, objective, designs, passive[spec.label]) for spec in specs})
    return design_cost


def design_costs(spec: EpisodeSpec, objective, designs, passive=None) -> np.ndarray:
    """The cost of each design of ``designs`` on ``spec`` (``Objective.cost``)."""
    costs = [objective.cost(law_metrics(spec, LinearLaw.of_designs(
        spec, designs[start:start + CHUNK])), passive)
        for start in range(0, len(designs), CHUNK)]
    return np.concatenate([np.asarray(c, dtype=float) for c in costs]) if costs \
        else np.empty(0)


def design_metrics(spec: EpisodeSpec, design, convention) -> dict:
    """``offline_episode_metrics`` of one design, gains or a law, as floats (of the plain car
    for ``qc_tuner.baselines.passive.PlainCar``)."""
    if is_plain_car(design):
        return passive_metrics(spec)
    metrics = law_metrics(spec, LinearLaw.of_designs(spec, [(design, convention)]))
    return {name: float(values[0]) for name, values in metrics.items() if name != 'diverged'}
