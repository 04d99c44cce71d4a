"""A tuning of qc_controller's gains (``pipeline.tune``'s subject without ``tune``): the
baselines fitted first (over DDS where the offline backend does not model the car), the
search refined and, searched offline first, confirmed over DDS; an infeasible best refused;
the linear view and the Pareto sweep after the validation."""

import math

import numpy as np

from qc_analysis.linear_response import expected_ride, plot_linear_view
from qc_common.written import written
from qc_tuner.baselines.preview_lq import is_law
from qc_tuner.dispatch import TunerError
from qc_tuner.objectives import within_limits
from qc_tuner.offline import modelled_offline, offline_episode_metrics
from qc_tuner.pareto_sweep import sweep
from qc_tuner.results import write_result
from qc_tuner.stages import CONFIRMED, DesignTuning, confirm_over_dds
from qc_tuner.study import Job, refine
from qc_tuner.suspensions import suspension_study

__all__ = ['TunedGains']
"""Candidates of an offline-first search measured over DDS, the best personal bests."""


class TunedGains(DesignTuning):
    """What is particular to tuning the four gains K of qc_controller."""

    def after_search(self, run, study, result) -> dict:
        """The refinement's best where it is better, and the confirmation over DDS."""
        out, studies = {}, [study]
        if run.options.refine_iterations:
            studies.append(refine(run.settings, run.search.evaluate, study,
                                  run.options.refine_iterations, run.log))
            out.update(_refined(result, studies[1]))
        if run.options.offline_first and run.pool is not None:
            out.update(_confirm(studies, run.backend.evaluate, result, run.log))
        return out

    def check_found(self, run, result) -> None:
        if not within_limits(result.best_cost, len(run.specs)):
            write_result(run.options.output, result.to_dict())
            raise TunerError(_infeasible(run.settings.objective, run.specs, result,
                                         run.options.output))

    def recorded_run(self, run, result):
        return None  # record_best runs best_gains

    def tuned_measure(self, run, result):
        gains, convention = result.best_gains, run.settings.episode.state_convention
        return lambda name, spec: run.backend.measure(name, spec, gains, convention)

    def measured_by(self, run) -> str:
        return run.backend.name

    def extras(self, run, result, fits, designs) -> dict:
        out = _expected(run, designs, result)
        if run.options.pareto_points:
            out.update(sweep(run, result, fits))
        if run.settings.episode.realistic.actuator.semi_active \
                and modelled_offline(run.settings.episode):
            out.update(suspension_study(run, result, run.log))
        return out

    def summary(self, result) -> list:
        same = _baseline_it_is(result)
        return ([f'the search found nothing better than {same}: the result is that design, '
                 'as fitted'] if same else []) + _unstable_as_sampled(result)


def _unstable_as_sampled(result) -> list:
    """A warning for each design of the result (the tuned K, the baselines' gains) whose
    loop sampled at the tuning's dt is unstable (``sampled_loop_radius`` >= 1): its episodes
    diverge whatever its continuous design promised."""
    from qc_controller.sampled_loop import sampled_loop_radius
    from qc_model.vehicle import VehicleParameters

    settings = result.to_dict()['settings']
    if settings.get('plant', {}).get('actuator') == 'semi_active':
        return []  # a wanted force the damper follows: dissipative, whatever the linear loop
    vehicle = VehicleParameters(**settings['vehicle_parameters'])
    designs = {'the tuned K': (result.best_gains, settings['state_convention'])}
    designs.update({name: (design['gains'], design['state_convention'])
                    for name, design in (result.section('baseline_designs') or {}).items()
                    if design.get('gains') is not None})
    lines = []
    for name, (gains, convention) in designs.items():
        radius = sampled_loop_radius(vehicle, gains, convention, settings['dt'])
        if radius >= 1.0:
            lines.append(f'warning: {name} {written(list(gains))} is unstable in the loop '
                         f'sampled at dt {settings["dt"]:g} s (spectral radius {radius:.4g} '
                         '>= 1): a smaller dt, or a discrete design (lqr_design:=discrete)')
    return lines


def _baseline_it_is(result) -> str:
    """The name of the measured baseline whose gains (on the tuning's state) the best is, if
    the search ended on one (a seed it could not better), else ''."""
    convention = result.to_dict()['settings']['state_convention']
    for name, design in (result.section('baseline_designs') or {}).items():
        gains = design.get('gains')
        if name == 'passive' or gains is None:
            continue
        # the body's rate is the second state on both: gains on it alone mean the same on each
        same_state = design['state_convention'] == convention or not np.any(np.delete(gains, 1))
        if same_state and np.allclose(gains, result.best_gains, rtol=1e-12, atol=0.0):
            return name
    return ''


def _refined(result, refinement) -> dict:
    """The result's best after the refinement, and its own record (``refine``)."""
    refined = refinement.result()
    out = {'refine': {name: refined[name] for name in ('best_gains', 'best_cost', 'history',
                                                       'episodes_scored')}}
    out['refine']['bounds'] = [list(refinement.settings.pso.lower),
                               list(refinement.settings.pso.upper)]
    if refined['best_cost'] < result.best_cost:
        out.update({name: refined[name] for name in ('best_gains', 'best_cost', 'best_itse')})
    return out


def _confirm(studies, evaluate, result, log) -> dict:
    """Measure the offline search's best candidates over DDS and keep the best there."""
    rows = [row for study in studies for row in study.best_candidates(CONFIRMED)]
    candidates, costs, best, largest = confirm_over_dds(
        rows, lambda gains: evaluate([Job(f'confirm_{i}', g) for i, g in enumerate(gains)]),
        log)
    itse = result.record['objective'] == 'itse'
    return {'best_gains': list(candidates[best][0]), 'best_cost': float(costs[best]),
            'best_itse': float(costs[best]) if itse else None,
            'confirmed': {'candidates': [{'gains': list(gains), 'offline_cost': offline,
                                          'cost': float(cost)}
                                         for (gains, offline), cost in zip(candidates, costs)],
                          'largest_relative_difference': largest}}


def _expected(run, designs, result) -> dict:
    """The PSD method's figures of the tuned gains and the baselines on the ideal car, on the
    tuning's ISO 8608 class and speed (``expected``), and the linear view's picture."""
    iso = [spec.road for spec in run.specs if spec.road.profile == 'iso8608']
    semi_active = run.settings.episode.realistic.actuator.semi_active
    if not iso or not run.options.linear_plot or semi_active:
        return {}  # (a semi-active damper's wanted force is no linear force: no PSD figures)
    road, vehicle = iso[0], run.settings.episode.vehicle
    band = (road.spatial_frequency_min, road.spatial_frequency_max)
    every = {'tuned': (result.best_gains, run.settings.episode.state_convention),
             **{name: design for name, design in designs.items() if not is_law(design[1])}}
    figures = {}
    for name, (gains, convention) in every.items():
        try:
            figures[name] = expected_ride(vehicle, gains, convention, road.iso_class,
                                          road.speed, band)
        except ValueError:  # unstable without the actuator's limit: no finite RMS
            figures[name] = None
    stable = {name: every[name] for name, value in figures.items() if value is not None}
    plot_linear_view(run.options.linear_plot, stable, vehicle)
    return {'expected': {'iso_class': road.iso_class, 'speed': float(road.speed),
                         'car': 'ideal (linear: no force limit, lag or lift-off)',
                         'designs': {name: value and {k: float(v) for k, v in value.items()}
                                     for name, value in figures.items()}},
            'linear_plot': run.options.linear_plot}


def _infeasible(objective, specs, result, output) -> str:
    """Why no candidate met the limits, naming them and how close the best came; or that
    none had a cost at all (every one diverged), which is not a limit."""
    if not math.isfinite(result.best_cost):
        return (f'no candidate had a finite cost on road {specs[0].label}: every episode '
                f'diverged (left divergence_limit = {specs[0].divergence_limit:g}) or failed; '
                'narrow the search box or seed it with a design that rides (the tuning, '
                f'without usable gains, is in {output})')
    best = offline_episode_metrics(specs[0], result.best_gains) \
        if modelled_offline(specs[0]) else {}
    broken = []
    if objective.travel_limit > 0:
        broken.append(f'travel_limit {objective.travel_limit:g} m (best: peak travel '
                      f'{best.get("travel_peak", math.nan):.4g} m)')
    if objective.force_limit > 0:
        broken.append(f'force_limit {objective.force_limit:g} N (best: peak force '
                      f'{best.get("force_peak", math.nan):.4g} N)')
    if objective.no_lift_off:
        broken.append(f'no_lift_off (best: the dynamic tyre load takes '
                      f'{100 * best.get("lift_off_ratio", math.nan):.0f} % of the static load)')
    return ('no candidate met the limits ' + '; '.join(broken) + ' on road '
            f'{specs[0].label}: loosen them or widen the search (the tuning, without '
            f'feasible gains, is in {output})')
