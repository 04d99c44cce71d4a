"""``report BAG...``: the figures of every recorded episode, as Markdown, CSV and plots.

    ros2 run qc_analysis report recordings/sil_2026_12_14-22_30_00
    ros2 run qc_analysis report recordings/run1 recordings/run2 -o recordings/compare

For each episode: the paper's Tables 3-8 columns (peak, peak time, trough, trough time, 2 %
settling time, 10-90 % and 0-100 % rise times, steady-state value) for z1, z1', z2, z2' and
z1 - z2, with times from the road event; ride metrics (RMS body acceleration, ISO 2631-1
Wk-weighted RMS and VDV, RMS suspension travel, RMS dynamic tyre load and its share of the
static load, peak |u|); the closed-loop poles from the recorded gains. Writes ``report.md``,
``response.csv``, ``ride.csv``, one ``time_<road>.png`` per road (each episode overlaid) and
``poles.png``.

Where the bags record them (``actuator_applied``, ``state_estimate``, a ``finished`` report's
``time_airborne``), the report adds a section on the actuator, the wheel and the estimator: peak
and RMS of the commanded and of the applied force, the time the wheel was off the ground, and
the RMS error of the state estimate in z1 - z2, z1', z2 - zr and z2' (also as a share of each
state's range); as ``realistic.csv``, with one ``estimate_<run>.png`` per run with an estimate
(estimate against the true state). Bags without them give neither.

The default output is ``<bag>/report`` for one bag directory. A bad argument or an unreadable
bag exits 2 with one line on stderr.
"""

import argparse
import csv
import datetime
import math
import os
import re
import sys

import numpy as np

from qc_analysis.controller_text import describe_controller
from qc_analysis.realistic_metrics import (
    ESTIMATED_STATES,
    deflection_states,
)
from qc_analysis.recorded_episodes import describe_road, read_episodes, recording_warnings
from qc_analysis.ride_metrics import peak_force
from qc_analysis.run_analysis import SIGNALS, analyse
from qc_analysis.tuning_report import tuning_section, verdict_line
from qc_common.result_file import read_result
from qc_common.startup import ArgumentParser, check_output, entry_point

__all__ = ['REALISTIC_COLUMNS', 'RIDE_COLUMNS', 'Report', 'build_report', 'main',
           'tuning_section']

PROG = 'report'
_RESPONSE_COLUMNS = (  # (csv name, Markdown heading, ResponseMetrics field, is a time)
    ('peak', 'peak', 'peak', False), ('peak_time_s', 't peak [s]', 'peak_time', True),
    ('trough', 'trough', 'trough', False), ('trough_time_s', 't trough [s]', 'trough_time', True),
    ('settling_time_2pct_s', 'settle 2 % [s]', 'settling_time', True),
    ('rise_time_10_90_s', 'rise 10-90 % [s]', 'rise_time_10_90', True),
    ('rise_time_0_100_s', 'rise 0-100 % [s]', 'rise_time_0_100', True),
    ('steady_state', 'steady state', 'final_value', False))
RIDE_COLUMNS = (  # (csv name, Markdown heading, RideMetrics field)
    ('rms_body_acceleration_m_s2', "RMS z1'' [m/s²]", 'rms_body_acceleration'),
    ('wk_rms_acceleration_m_s2', 'Wk RMS [m/s²]', 'rms_weighted_acceleration'),
    ('vdv_m_s1_75', 'VDV [m/s^1.75]', 'vdv'),
    ('rms_suspension_travel_mm', 'RMS travel [mm]', 'rms_suspension_travel'),
    ('rms_dynamic_tire_load_n', 'RMS dyn. tyre load [N]', 'rms_dynamic_tire_load'),
    ('dynamic_tire_load_share_pct', 'of static [%]', 'dynamic_tire_load_share'),
    ('peak_force_n', 'peak abs(u) [N]', 'peak_force'))
_RIDE_SCALE = {'rms_suspension_travel': 1e3, 'dynamic_tire_load_share': 100.0}
REALISTIC_COLUMNS = (  # (csv name, Markdown heading, RealisticMetrics field)
    ('peak_force_n', 'peak abs(u) [N]', 'peak_force'),
    ('rms_force_n', 'RMS u [N]', 'rms_force'),
    ('peak_applied_force_n', 'peak abs(applied) [N]', 'peak_applied_force'),
    ('rms_applied_force_n', 'RMS applied [N]', 'rms_applied_force'),
    ('time_airborne_s', 'airborne [s]', 'time_airborne'))


class Report:
    """A written report: ``markdown`` (its text), ``paths`` (every file written), ``plots``,
    ``warnings`` (what the reader must know about the recordings, also at the report's top)."""

    def __init__(self, markdown, paths, plots, warnings=()):
        self.markdown = markdown
        self.paths = paths
        self.plots = plots
        self.warnings = list(warnings)


def _figure(value, scale=1.0):
    return '—' if value is None or not math.isfinite(value) else f'{value * scale:.4g}'


def _labels(episodes):
    """A label per episode: its name, with the bag (and namespace) where names repeat."""
    names = [e.name for e in episodes]
    labels = []
    for e in episodes:
        label = e.name
        if names.count(e.name) > 1:
            label = f'{os.path.basename(os.path.normpath(e.bag))}{e.namespace.rstrip("/")}' \
                    f'/{e.name}'
        labels.append(label)
    return labels


def _road_key(episode):
    road = episode.road
    return describe_road(road) if road is not None else 'road not recorded'


def _slug(text, empty='road'):
    return re.sub(r'[^a-zA-Z0-9]+', '_', text).strip('_').lower() or empty


def _markdown(analyses, labels, bags, plots):
    lines = ['# Quarter-car report', '', 'Bags: ' + ', '.join(f'`{b}`' for b in bags), '',
             '## Runs', '', '| run | road | outcome | states recorded | controller |',
             '|---|---|---|---:|---|']
    for a, label in zip(analyses, labels):
        e = a.episode
        controller = describe_controller(e.node_parameters('controller'))
        if e.external_controller is not None:
            node, values = e.external_controller
            controller = f'yours: {e.namespace.rstrip("/")}/{node}' + (
                ' (' + ', '.join(f'{k} {v:.4g}' for k, v in sorted(values.items())) + ')'
                if values else '')
        outcome = e.finished.outcome.value if e.finished else '—'
        states = str(e.time.size)
        if e.finished and e.finished.states != e.time.size:  # the recorder missed some
            states += f' of {e.finished.states}'
        lines.append(f'| {label} | {_road_key(e)} | {outcome} | {states} | {controller} |')
    lines += ['', '## Time response', '',
              'Times from the road event; rise and settling are not defined (—) for a road '
              'whose excitation never ends or a response that returns to where it began.']
    for name, unit, scale in SIGNALS:
        lines += ['', f'### {name} [{unit}]', '',
                  '| run | ' + ' | '.join(h for _, h, _, _ in _RESPONSE_COLUMNS) + ' |',
                  '|---|' + '---:|' * len(_RESPONSE_COLUMNS)]
        for a, label in zip(analyses, labels):
            m = a.response[name]
            cells = [_figure(getattr(m, f), 1.0 if is_time else scale)
                     for _, _, f, is_time in _RESPONSE_COLUMNS]
            lines.append(f'| {label} | ' + ' | '.join(cells) + ' |')
    lines += ['', '## Ride', '',
              'Over the whole record. Body acceleration from eq. 4 at each sample; Wk and VDV '
              'per ISO 2631-1; dynamic tyre load against the static load (M1 + M2) g.', '',
              '| run | ' + ' | '.join(h for _, h, _ in RIDE_COLUMNS) + ' |',
              '|---|' + '---:|' * len(RIDE_COLUMNS)]
    for a, label in zip(analyses, labels):
        cells = [_ride_cell(a, f) for _, _, f in RIDE_COLUMNS]
        lines.append(f'| {label} | ' + ' | '.join(cells) + ' |')
    if _has_realistic(analyses):
        lines += _realistic_lines(analyses, labels)
    lines += ['', '## Closed-loop poles [1/s]', '']
    for a, label in zip(analyses, labels):
        if a.poles is not None:
            poles = ', '.join(_pole(p) for p in sorted(a.poles, key=lambda p: (p.real, p.imag)))
        elif a.episode.law != 'state_feedback':
            poles = f'none: its law, {a.episode.law}, is not u = -K x'
        else:
            poles = 'not known (gains or car not recorded)'
        lines.append(f'- {label}: {poles}')
    if plots:
        lines += ['', '## Plots', ''] + [f'- `{os.path.basename(p)}`' for p in plots]
    return '\n'.join(lines) + '\n'


def _has_realistic(analyses):
    """Whether any run records an applied force, a time airborne or a state estimate."""
    return any(a.realistic is not None and a.realistic.recorded for a in analyses)


def _realistic_lines(analyses, labels):
    """The Markdown lines of the actuator, wheel and estimator section."""
    lines = ['', '## Actuator, wheel and estimator', '',
             'Over the whole record. The force the controller commanded (u) and the one the '
             'actuator applied after its force limit and lag; the time the wheel was off the '
             'ground; — where not recorded.', '',
             '| run | ' + ' | '.join(h for _, h, _ in REALISTIC_COLUMNS) + ' |',
             '|---|' + '---:|' * len(REALISTIC_COLUMNS)]
    for a, label in zip(analyses, labels):
        cells = [_figure(getattr(a.realistic, f)) for _, _, f in REALISTIC_COLUMNS]
        lines.append(f'| {label} | ' + ' | '.join(cells) + ' |')
    estimated = [(a, label) for a, label in zip(analyses, labels)
                 if a.realistic.estimation_error_rms is not None]
    if not estimated:
        return lines
    lines += ['', '### Estimation error (RMS)', '',
              "The controller's state estimate against the true state at the same stamps, in "
              "the deflection coordinates it can observe, and as a share of the true state's "
              'range over the run.', '',
              '| run | ' + ' | '.join(f'{name} [{unit}] | of range [%]'
                                     for _, name, unit, _ in ESTIMATED_STATES) + ' |',
              '|---|' + '---:|' * (2 * len(ESTIMATED_STATES))]
    for a, label in estimated:
        cells = []
        for i, (_, _, _, scale) in enumerate(ESTIMATED_STATES):
            cells += [_figure(a.realistic.estimation_error_rms[i], scale),
                      _figure(a.realistic.estimation_error_share[i], 100.0)]
        lines.append(f'| {label} | ' + ' | '.join(cells) + ' |')
    return lines


def _estimate_columns():
    """(csv name, index in ESTIMATED_STATES, scale) of the estimation error columns."""
    columns = []
    for i, (key, _, unit, scale) in enumerate(ESTIMATED_STATES):
        columns += [(f'estimate_rms_{key}_{unit.replace("/", "_")}', i, scale),
                    (f'estimate_rms_{key}_pct', i, None)]
    return columns


def _estimate_value(realistic, index, scale):
    """An estimation error figure: the RMS in its unit, or (``scale`` None) its % of range."""
    if realistic.estimation_error_rms is None:
        return math.nan
    if scale is None:
        return float(realistic.estimation_error_share[index]) * 100.0
    return float(realistic.estimation_error_rms[index]) * scale


def _write_realistic_csv(analyses, labels, out_dir):
    path = os.path.join(out_dir, 'realistic.csv')
    estimate_columns = _estimate_columns()
    with open(path, 'w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(['run', 'bag', 'namespace', 'episode']
                        + [c for c, _, _ in REALISTIC_COLUMNS] + [c for c, _, _ in
                                                                  estimate_columns])
        for a, label in zip(analyses, labels):
            e, r = a.episode, a.realistic
            writer.writerow([label, e.bag, e.namespace, e.name]
                            + [repr(getattr(r, f)) for _, _, f in REALISTIC_COLUMNS]
                            + [repr(_estimate_value(r, i, scale))
                               for _, i, scale in estimate_columns])
    return path


def _estimate_plot(path, label, episode):
    """Estimate against truth over time, one panel per state of ESTIMATED_STATES."""
    from matplotlib.figure import Figure

    truth = deflection_states(episode.positions, episode.velocities)
    estimate = deflection_states(episode.estimate_positions, episode.estimate_velocities)
    figure = Figure(figsize=(10, 10), layout='constrained')
    axes = figure.subplots(len(ESTIMATED_STATES), 1, sharex=True)
    for i, (axis, (_, name, unit, scale)) in enumerate(zip(axes, ESTIMATED_STATES)):
        axis.plot(episode.time, truth[:, i] * scale, 'k', linewidth=1.2, label='true')
        axis.plot(episode.time, estimate[:, i] * scale, linewidth=1.0, label='estimate')
        axis.set_ylabel(f'{name} [{unit}]')
        axis.grid(True, alpha=0.3)
    axes[0].legend(loc='best', fontsize='small')
    axes[0].set_title(f'{label}: state estimate against the true state')
    axes[-1].set_xlabel('sim time [s]')
    figure.savefig(path, dpi=90)


def _estimate_plots(analyses, labels, out_dir):
    """Write ``estimate_<run>.png`` for each run with an estimate; their paths."""
    paths = []
    for a, label in zip(analyses, labels):
        if a.episode.estimate_positions is None or a.episode.estimate_velocities is None:
            continue
        stem = f'estimate_{_slug(label, "run")}'
        path, n = os.path.join(out_dir, f'{stem}.png'), 1
        while path in paths:  # two labels may give the same file name
            n += 1
            path = os.path.join(out_dir, f'{stem}_{n}.png')
        _estimate_plot(path, label, a.episode)
        paths.append(path)
    return paths


def _pole(p):
    if abs(p.imag) < 1e-9 * max(1.0, abs(p.real)):
        return f'{p.real:.4g}'
    return f'{p.real:.4g} {"+" if p.imag > 0 else "-"} {abs(p.imag):.4g}j'


def _ride_value(analysis, field):
    if field == 'peak_force':
        return peak_force(analysis.episode.force)
    if analysis.ride is None:
        return math.nan
    return getattr(analysis.ride, field) * _RIDE_SCALE.get(field, 1.0)


def _ride_cell(analysis, field):
    return _figure(_ride_value(analysis, field))


def _write_csvs(analyses, labels, out_dir):
    response_path = os.path.join(out_dir, 'response.csv')
    with open(response_path, 'w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(['run', 'bag', 'namespace', 'episode', 'signal', 'unit']
                        + [c for c, _, _, _ in _RESPONSE_COLUMNS])
        for a, label in zip(analyses, labels):
            e = a.episode
            for name, unit, scale in SIGNALS:
                m = a.response[name]
                writer.writerow([label, e.bag, e.namespace, e.name, name, unit] + [
                    repr(getattr(m, f) * (1.0 if is_time else scale))
                    for _, _, f, is_time in _RESPONSE_COLUMNS])
    ride_path = os.path.join(out_dir, 'ride.csv')
    with open(ride_path, 'w', newline='') as f:
        writer = csv.writer(f)
        writer.writerow(['run', 'bag', 'namespace', 'episode', 'road']
                        + [c for c, _, _ in RIDE_COLUMNS])
        for a, label in zip(analyses, labels):
            e = a.episode
            writer.writerow([label, e.bag, e.namespace, e.name, _road_key(e)]
                            + [repr(_ride_value(a, f)) for _, _, f in RIDE_COLUMNS])
    return [response_path, ride_path]


def _time_plot(path, road, analyses, labels):
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 10), layout='constrained')
    axes = figure.subplots(4, 1, sharex=True)
    panels = (('body z1 [mm]', lambda e: e.positions[:, 0] * 1e3),
              ('suspension travel z1 - z2 [mm]', lambda e: (e.positions[:, 0]
                                                             - e.positions[:, 1]) * 1e3),
              ('tyre deflection z2 - zr [mm]', lambda e: (e.positions[:, 1]
                                                          - e.positions[:, 2]) * 1e3),
              ('actuator force u [N]', lambda e: e.force))
    for a, label in zip(analyses, labels):
        for axis, (_, values) in zip(axes, panels):
            axis.plot(a.episode.time, values(a.episode), label=label, linewidth=1.2)
    first = analyses[0].episode
    axes[0].plot(first.time, first.positions[:, 2] * 1e3, 'k--', linewidth=0.8, label='road zr')
    for axis, (title, _) in zip(axes, panels):
        axis.set_ylabel(title)
        axis.grid(True, alpha=0.3)
    axes[0].legend(loc='best', fontsize='small')
    axes[0].set_title(road)
    axes[-1].set_xlabel('sim time [s]')
    figure.savefig(path, dpi=90)


def _pole_plot(path, analyses, labels):
    from matplotlib.figure import Figure

    groups = {}  # one marker set per distinct closed loop
    for a, label in zip(analyses, labels):
        if a.poles is None:
            continue
        key = tuple(np.round(np.sort_complex(a.poles), 9))
        groups.setdefault(key, (a.poles, []))[1].append(label)
    if not groups:
        return False
    figure = Figure(figsize=(8, 6), layout='constrained')
    axis = figure.subplots()
    markers = 'oxs^vD*+P'
    for i, (poles, names) in enumerate(groups.values()):
        name = names[0] if len(names) == 1 else f'{names[0]} (+{len(names) - 1} same)'
        axis.scatter(poles.real, poles.imag, marker=markers[i % len(markers)], s=60, label=name)
    axis.axvline(0.0, color='k', linewidth=0.8)
    axis.axhline(0.0, color='k', linewidth=0.5)
    axis.set_xlabel('real [1/s]')
    axis.set_ylabel('imaginary [rad/s]')
    axis.set_title('closed-loop poles from the recorded gains')
    axis.grid(True, alpha=0.3)
    axis.legend(loc='best', fontsize='small')
    figure.savefig(path, dpi=90)
    return True


def _tuning_result(bags):
    """The tuner result a bag directory holds (``tuning.yaml``, as the main job leaves it), or
    None."""
    for bag in bags:
        path = os.path.join(bag, 'tuning.yaml')
        if os.path.isfile(path):
            result = read_result(path)
            if 'comparison' in result:
                return result
    return None


def build_report(bags, out_dir, plots=True) -> Report:
    """Read ``bags``, write the report into ``out_dir`` and return it. A bag directory that
    holds the tuning result (``tuning.yaml``) gets the tuned gains' comparison with the
    baselines first.

    Raises
    ------
    ValueError
        If a bag cannot be read or none holds an episode with at least two states.
    """
    episodes = [e for bag in bags for e in read_episodes(bag)]
    warnings = recording_warnings(episodes)
    episodes = [e for e in episodes if e.time.size >= 2]
    if not episodes:
        raise ValueError(f'no episode with at least 2 states in {", ".join(bags)}')
    analyses = [analyse(e) for e in episodes]
    labels = _labels(episodes)
    os.makedirs(out_dir, exist_ok=True)
    plot_paths = []
    if plots:
        by_road = {}
        for a, label in zip(analyses, labels):
            by_road.setdefault(_road_key(a.episode), []).append((a, label))
        for road, members in by_road.items():
            path = os.path.join(out_dir, f'time_{_slug(road)}.png')
            _time_plot(path, road, [a for a, _ in members], [label for _, label in members])
            plot_paths.append(path)
        poles_path = os.path.join(out_dir, 'poles.png')
        if _pole_plot(poles_path, analyses, labels):
            plot_paths.append(poles_path)
        plot_paths += _estimate_plots(analyses, labels, out_dir)
    markdown = _markdown(analyses, labels, bags, plot_paths)
    tuning = _tuning_result(bags)
    if tuning is not None:
        title, _, rest = markdown.partition('\n')
        # the verdict first: a user who reads one line reads whether the tuning is worth having
        markdown = f'{verdict_line(tuning)}\n\n{title}\n\n{tuning_section(tuning)}{rest}'
    if warnings:
        title, _, rest = markdown.partition('\n')
        markdown = f'{title}\n\n' + ''.join(f'> **Warning:** {w}.\n>\n' for w in warnings) \
            + rest
    md_path = os.path.join(out_dir, 'report.md')
    with open(md_path, 'w') as f:
        f.write(markdown)
    paths = [md_path] + _write_csvs(analyses, labels, out_dir)
    if _has_realistic(analyses):
        paths.append(_write_realistic_csv(analyses, labels, out_dir))
    paths += plot_paths
    return Report(markdown, paths, plot_paths, warnings)


def default_output(bags) -> str:
    """``<bag>/report`` for one bag directory, ``<file>_report`` beside one .mcap file, else
    ``recordings/report_<date-time>``."""
    if len(bags) == 1:
        bag = os.path.normpath(bags[0])
        return os.path.join(bag, 'report') if os.path.isdir(bag) else \
            os.path.splitext(bag)[0] + '_report'
    stamp = datetime.datetime.now().strftime('%Y_%m_%d-%H_%M_%S')
    return os.path.join('recordings', f'report_{stamp}')


@entry_point(PROG)
def main(argv=None):
    """Entry point of ``ros2 run qc_analysis report``; returns the exit status."""
    parser = ArgumentParser(
        prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('bags', nargs='+', metavar='BAG',
                        help='bag directories or .mcap files recorded from node sets')
    parser.add_argument('-o', '--output', default=None,
                        help='directory to write into (default: see above)')
    parser.add_argument('--no-plots', action='store_true', help='write tables only')
    parser.add_argument('--quiet', action='store_true', help='do not print the Markdown')
    parser.add_argument('--overwrite', action='store_true',
                        help='replace the files of an existing output directory')
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    out_dir = args.output or default_output(args.bags)
    check_output(out_dir, 'output directory', overwrite=args.overwrite, directory=True,
                 how_to_overwrite='--overwrite')
    try:
        report = build_report(args.bags, out_dir, plots=not args.no_plots)
    except (ValueError, OSError) as exc:
        print(f'{PROG}: error: {exc}', file=sys.stderr)
        return 2
    for warning in report.warnings:
        print(f'{PROG}: warning: {warning}', file=sys.stderr)
    if not args.quiet:
        print(report.markdown)
    for path in report.paths:
        print(f'wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
