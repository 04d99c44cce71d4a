"""Stages every tuning shares, of gains or of node parameters (``tuned_gains``,
``tuned_parameters``): the baselines fitted, the study started or resumed, the designs to beat
and their record, the objective in words (ROS-free; episodes run by callables)."""

import math
import os

import numpy as np

from qc_tuner.baselines import baseline_designs, design_parameters, fit_designs, fitted_for
from qc_tuner.baselines.passive import PlainCar
from qc_tuner.baselines.preview_lq import is_law
from qc_tuner.dispatch import TunerError
from qc_tuner.offline import modelled_offline, offline_design_cost
from qc_tuner.study import Study

__all__ = ['CONFIRMED', 'DesignTuning', 'confirm_over_dds', 'describe_objective',
           'described_designs', 'designs_to_beat', 'fit_baselines', 'start_tuning']

CONFIRMED = 8
"""How many of an offline search's best candidates are measured over DDS before the best is
chosen."""


def confirm_over_dds(rows, evaluate, log):
    """The ``CONFIRMED`` distinct candidates of least offline cost among ``rows`` ``(candidate,
    offline cost)``, measured by ``evaluate(candidates)`` over DDS: ``(candidates, costs, best,
    largest)``: ``[(candidate, offline cost)]``, their costs there, the index of the least and
    the largest relative difference between the two costs."""
    chosen = {}
    finite = [row for row in rows if math.isfinite(row[1])] or list(rows)
    for candidate, cost in sorted(finite, key=lambda row: row[1]):  # each with its lowest cost
        chosen.setdefault(candidate, cost)
    candidates = list(chosen.items())[:CONFIRMED]
    costs = evaluate([candidate for candidate, _ in candidates])
    largest = max((abs(cost - offline) / max(abs(offline), 1e-300)
                   for (_, offline), cost in zip(candidates, costs)
                   if math.isfinite(cost) and math.isfinite(offline)), default=math.nan)
    log(f'confirmed over DDS: the {len(candidates)} best candidates of the offline search; '
        f'largest relative difference from their offline cost {largest:.2g}')
    return candidates, costs, int(np.argmin(costs)), float(largest)


def fit_baselines(settings, options, specs, passive, measure, log) -> dict:
    """The fitted designs the tuning needs: its seeds, and for ``ride`` every baseline."""
    names = set(settings.fitted_seeds)
    if settings.objective.name == 'ride':
        names |= set(fitted_for(settings.episode))
    if not names:
        return {}
    if modelled_offline(settings.episode):
        cost, where, coarse = offline_design_cost(specs, settings.objective, passive), \
            'offline (the same to 1e-9 as over DDS)', False
    else:
        cost, where, coarse = _measured_design_cost(specs, settings.objective, passive,
                                                    measure), 'over DDS', True
    log(f'fitting {", ".join(sorted(names))} to the objective on '
        f'{", ".join(s.label for s in specs)}, {where}')
    return fit_designs(names, settings.episode, cost, options.skyhook_bounds, log,
                       coarse)


def _measured_design_cost(specs, objective, passive, measure):
    def design_cost(designs):
        return objective.combined({spec.label: np.array([objective.cost(
            measure(f'fit_{spec.label}', spec, gains, convention), passive[spec.label])
            for gains, convention in designs]) for spec in specs})
    return design_cost


def start_tuning(settings, options, evaluate, fits, log) -> Study:
    checkpoint = options.checkpoint
    if options.resume and os.path.exists(checkpoint):
        try:
            tuning = Study.resume(checkpoint, settings, evaluate, log)
        except ValueError as exc:
            raise TunerError(str(exc)) from None
        log(f'resuming {checkpoint} after iteration {tuning.iteration}')
        return tuning
    if options.resume:
        log(f'resume: no checkpoint {checkpoint} yet, starting afresh')
    return Study(settings, evaluate, log, checkpoint, fits)


def designs_to_beat(settings, fits) -> dict:
    """``{name: (gains, convention)}`` of the baselines to measure."""
    designs = baseline_designs(settings.episode.vehicle, fits)
    if settings.episode.realistic.actuator.semi_active:
        # passive is the plain car, not the damper at c_min that u = 0 asks for
        designs['passive'] = (PlainCar(), 'absolute')
    if settings.episode.realistic.state_source == 'estimator':
        # an estimate has no absolute heights: the baselines that need none
        designs = {name: (gains, convention) for name, (gains, convention) in designs.items()
                   if convention == 'deflection' or name == 'passive'}
        designs['passive'] = ([0.0] * 4, 'deflection')
    return designs


def described_designs(designs, fits) -> dict:
    """``{name: {gains, state_convention, parameters}}`` of each measured baseline (the
    fitted ones' parameters as fitted): the result's ``baseline_designs``."""
    return {name: {**({'law': gains.described()} if is_law(convention) else
                       {'gains': [float(k) for k in gains]}),
                   'state_convention': convention, 'parameters': design_parameters(name, fits)}
            for name, (gains, convention) in designs.items()}


class DesignTuning:
    """What a tuning of qc_controller's design (its gains, or its law) does as a gains tuning
    does (``tuned_gains``, ``tuned_law``): no values at start, the baselines fitted first and
    measured where the design is."""

    what = ''  # what the log says is tuned

    def values_at_start(self, run):
        return run.settings

    def fit_baselines(self, run) -> dict:
        return fit_baselines(run.settings, run.options, run.specs, run.passive,
                             run.backend.measure, run.log)

    def designs_to_beat(self, run, fits) -> dict:
        return designs_to_beat(run.settings, fits)

    def baseline_measure(self, run):
        return run.backend.measure

    def after_training(self, run, result) -> dict:
        return {}

    def describe(self, run) -> str:
        settings, options = run.settings, run.options
        spec, specs = settings.episode, run.specs
        ahead = spec.realistic.lookahead_time
        return (f'tuning {self.what or settings.search_space} by {settings.describe_search()} x '
                f'{len(specs)} road(s) ({", ".join(s.label for s in specs)}), '
                f'episodes of {spec.steps} steps (dt {spec.dt:g} s, {spec.duration:g} s), '
                f'objective {describe_objective(settings.objective, spec)}, car: '
                f'{spec.realistic.actuator.describe() or "ideal actuator and tyre"}'
                + (f', {ahead:g} s of look-ahead' if ahead else '') + f', seed {settings.pso.seed}'
                + (f', seeded with {", ".join(settings.seed_designs)}'
                   if settings.seed_designs else '')
                + f', backend {options.backend}'
                + (' (searching offline first, the best confirmed over DDS)'
                   if options.offline_first else ''))


def describe_objective(objective, spec) -> str:
    text = (f'ITSE of e = {spec.itse_signal}' if objective.name == 'itse' else
            'Wk RMS / passive' + (f' + {objective.road_holding_weight:g} x tyre load RMS / '
                                  'passive' if objective.road_holding_weight else ''))
    limits = [f'{name} {value:g} {unit}' for name, value, unit in (
        ('travel_limit', objective.travel_limit, 'm'),
        ('force_limit', objective.force_limit, 'N')) if value > 0]
    if objective.no_lift_off:
        limits.append('no lift-off')
    return text + (f' under {", ".join(limits)}' if limits else '')
