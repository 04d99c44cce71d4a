"""Writes ``docs/paper_study.md`` (and its figures) from the study's bags (see ``study.py``)."""

import csv
import math
import os
import shutil

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from qc_analysis import paper_study as ps  # noqa: E402
from qc_analysis import study_files  # noqa: E402
from qc_analysis.recorded_episodes import read_episodes  # noqa: E402
from qc_analysis.report import RIDE_COLUMNS, build_report  # noqa: E402

__all__ = ['write_document']

_HEADINGS = {'peak_time': 'peak time [s]', 'settling_time': 'settling [s]',
             'rise_time': 'rise 0-100 % [s]', 'trough_time': 'trough time [s]', 'peak': 'peak',
             'trough': 'trough', 'steady_state': 'steady state',
             'steady_peak': 'steady peak', 'steady_trough': 'steady trough'}
_OFFLINE = {'settling_time', 'steady_state', 'steady_peak', 'steady_trough'}


def _number(value):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return '—'
    return f'{value:.5g}'


def _difference(ours, printed):
    if printed is None or ours is None or not math.isfinite(ours):
        return '—'
    if printed == 0.0:
        return f'{ours:+.2g} abs'
    return f'{100 * (ours / printed - 1):+.1f} %'


def _state_matrix(episode):
    p, v = episode.positions, episode.velocities
    return np.column_stack([p[:, 0], v[:, 0], p[:, 1], v[:, 1]])


def _paper_part(study, paper_bag, figure_dir, rel):
    episodes = {e.name: e for e in read_episodes(paper_bag)}
    lines, agreement, reproduced = [], [], {'yes': 0, 'all': 0}
    for case in ps.CASES:
        episode = episodes[case.name]
        t, y = episode.time, _state_matrix(episode)
        offline_t, offline_y = ps.long_response(study, case, t[-1], 0.01)
        n = min(len(t), len(offline_t))
        scale = np.abs(offline_y[:n]).max(axis=0)
        agreement.append((case.loop, float((np.abs(y[:n] - offline_y[:n]) / scale).max())))
        long_t, long_y = ps.long_response(study, case, 12000.0 if case.loop == 'open' else 400.0,
                                          0.05)
        figures = ps.paper_figures(case, t, y, long_t, long_y, study)
        number, printed = ps.PRINTED[(case.loop, case.road)]
        columns = ps.COLUMNS[case.road]
        lines += ['', f'### Table {number}: {case.loop} loop, {case.road} '
                      f'(paper Fig. {ps.FIGURE[(case.loop, case.road)]})', '',
                  '| state | ' + ' | '.join(f'{_HEADINGS[c]}{" *" if c in _OFFLINE else ""}'
                                            for c in columns) + ' |',
                  '|---|' + '---|' * len(columns)]
        for state in ps.STATES:
            cells = []
            for column, paper_value in zip(columns, printed[state]):
                ours = figures[state].get(column)
                cells.append(f'{_number(ours)} / {_number(paper_value)} '
                             f'({_difference(ours, paper_value)})')
                if paper_value and ours is not None and math.isfinite(ours):
                    reproduced['all'] += 1
                    reproduced['yes'] += abs(ours / paper_value - 1) <= 0.03
            lines.append(f'| {state} | ' + ' | '.join(cells) + ' |')
        path = os.path.join(figure_dir, f'fig{ps.FIGURE[(case.loop, case.road)]}.png')
        _response_plot(path, case, t, y, offline_t, offline_y)
        lines += ['', f'![{case.name}]({rel}/{os.path.basename(path)})']
    return lines, agreement, reproduced


def _response_plot(path, case, t, y, offline_t, offline_y):
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True)
    for i, (ax, state) in enumerate(zip(axes.flat, ps.STATES)):
        ax.plot(t, y[:, i], label='node set (bag)')
        ax.plot(offline_t, offline_y[:, i], '--', label='offline (scipy lsim)')
        ax.set_title(state)
        ax.grid(True)
    axes[1, 0].set_xlabel('time [s]')
    axes[1, 1].set_xlabel('time [s]')
    axes[0, 0].legend()
    fig.suptitle(f'as published: {case.loop} loop, {case.road}')
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _pole_plot(path, study):
    fig, ax = plt.subplots(figsize=(7, 5))
    for poles, label, marker in ((np.linalg.eigvals(study.A), 'open loop (Fig. 17)', 'x'),
                                 (np.linalg.eigvals(study.closed_loop()),
                                  'closed loop (Fig. 18)', 'o')):
        ax.scatter(poles.real, poles.imag, marker=marker, s=60, label=label)
    printed = [p for ps_ in ps.PRINTED_POLES.values() for p in ps_]
    printed += [p.conjugate() for p in printed]
    ax.scatter([p.real for p in printed], [p.imag for p in printed], marker='+', s=120,
               color='k', label='printed')
    ax.set_xlabel('real [1/s]')
    ax.set_ylabel('imaginary [rad/s]')
    ax.grid(True)
    ax.legend()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _pole_lines(study):
    lines = ['| poles | computed | printed |', '|---|---|---|']
    for name, A in (('open loop', study.A), ('closed loop', study.closed_loop())):
        computed = sorted((p for p in np.linalg.eigvals(A) if p.imag > 0), key=lambda p: p.real)
        printed = sorted(ps.PRINTED_POLES['open' if name == 'open loop' else 'closed'],
                         key=lambda p: p.real)
        lines.append(f'| {name} | ' + ', '.join(f'{p.real:.4f} ± {p.imag:.4f}j'
                                                  for p in computed)
                     + ' | ' + ', '.join(f'{p.real:.4f} ± {p.imag:.4f}j' for p in printed) + ' |')
    k_from_p = (ps.R ** -1) * (study.B.T @ ps.PRINTED_P)[0]
    lines += ['', f'K = lqr(A, B, diag{ps.Q_DIAG}, 1e-6/122.1343) by python-control: '
                  f'[{", ".join(f"{k:.1f}" for k in study.gains)}]; R⁻¹BᵀP of the printed P: '
                  f'[{", ".join(f"{k:.1f}" for k in k_from_p)}] (largest difference '
                  f'{100 * np.abs(study.gains / k_from_p - 1).max():.3f} %). The printed '
                  f'"Gbest" {list(ps.PRINTED_GBEST)} gives closed-loop poles '
                  + ', '.join(f'{p.real:.4f} ± {abs(p.imag):.4f}j' for p in sorted(
                      (p for p in np.linalg.eigvals(study.A - study.B @ np.array(
                          [ps.PRINTED_GBEST])) if p.imag >= 0), key=lambda p: p.real))
                  + f' instead. Closed-loop prescale N = {study.prescale:.6g}.']
    return lines


def _physical_part(physical_bag, figure_dir, rel):
    out = os.path.join(figure_dir, 'physical')
    report = build_report([physical_bag], out)
    text = report.markdown.replace('\n## ', '\n### ').replace('# Quarter-car report', '')
    text = text.split('\n### Plots')[0]
    lines = [text.strip(), ''] + [f'![{os.path.basename(p)}]({rel}/physical/'
                                  f'{os.path.basename(p)})' for p in report.plots]
    ride = ['| controller | ' + ' | '.join(h for _, h, _ in RIDE_COLUMNS) + ' |',
            '|---|' + '---:|' * len(RIDE_COLUMNS)]
    rows = {}
    with open(os.path.join(out, 'ride.csv'), newline='') as f:
        for row in csv.DictReader(f):
            if row['episode'].startswith('iso_c_20_'):
                rows[row['episode'][len('iso_c_20_'):]] = row
                cells = [_number(float(row[c])) for c, _, _ in RIDE_COLUMNS]
                ride.append(f'| {row["episode"][len("iso_c_20_"):]} | ' + ' | '.join(cells) + ' |')
    comfort = min(rows, key=lambda name: float(rows[name]['wk_rms_acceleration_m_s2']))
    grip = min(rows, key=lambda name: float(rows[name]['rms_dynamic_tire_load_n']))
    ride += ['', f'Lowest Wk-weighted acceleration (comfort): **{comfort}**; lowest dynamic tyre '
                 f'load (road holding): **{grip}**; the two pull against each other.']
    return lines, ride


def _table1_poles() -> str:
    from qc_model.model import quarter_car
    from qc_model.vehicle import vehicle_preset

    poles = [p for p in quarter_car(vehicle_preset('table1')).poles() if p.imag > 0]
    poles.sort(key=abs, reverse=True)
    return ' and '.join(f'{p.real:.4g} ± {p.imag:.4g}j' for p in poles)


def write_document(args, study, tuning, paper_bag, physical_bag, log_dir, command):
    """Write ``args.output`` and its figures; ``command`` is the command line that made it."""
    output = args.output
    figure_dir = study_files.figure_dir(output)
    rel = os.path.basename(figure_dir)
    if os.path.isdir(figure_dir):  # checked at the start (study_files.check_study_outputs)
        shutil.rmtree(figure_dir)
    os.makedirs(figure_dir)
    open(os.path.join(figure_dir, study_files.FIGURES_MARK), 'w').close()
    paper_lines, agreement, reproduced = _paper_part(study, paper_bag, figure_dir, rel)
    _pole_plot(os.path.join(figure_dir, 'poles.png'), study)
    physical_lines, ride = _physical_part(physical_bag, figure_dir, rel)
    text = TEMPLATE.format(
        command=command, reduced=' (reduced form)' if args.reduced else '',
        poles='\n'.join(_pole_lines(study)), rel=rel,
        open_agreement=max(a for loop, a in agreement if loop == 'open'),
        closed_agreement=max(a for loop, a in agreement if loop == 'closed'),
        tables='\n'.join(paper_lines),
        reproduced=reproduced['yes'], compared=reproduced['all'],
        tuned=', '.join(f'{k:.1f}' for k in tuning['best_gains']),
        tuned_itse=tuning['best_itse'], physical='\n'.join(physical_lines),
        ride='\n'.join(ride), table1_poles=_table1_poles(), gbest=list(ps.PRINTED_GBEST),
        abdussalam=list(ps.ABDUSSALAM_K))
    with open(output, 'w', encoding='utf-8') as f:
        f.write(text)


TEMPLATE = """# The paper, reproduced and corrected

Generated by `{command}`{reduced}; do not edit. The paper is O. E. Agbroko and E. O. Ogunti,
"Gbest-IWM-PSO tuned LQR for an active quarter-car suspension" (2023);
[`paper_errata.md`](paper_errata.md) says how its printed numbers came about.

## 1. As published

The paper's numbers come from a model that is not its Table 1 car: masses 1000 times too large
(M1 = 300 000, M2 = 59 000), the actuator force on the sprung mass only, the "roads" fed in as
force or reference inputs (a unit step; sin(t) for 0 ≤ t < π; sin(t)), and the closed loop using
the LQR gain of its Q and R, not the "Gbest" it prints. The study runs exactly that through the
node set: plant `vehicle: paper_as_published`, `road_input: force` (the road signal times
`road_force_gain` acts on the actuator's channel; the closed-loop pot-hole is prescaled by N so
the body settles at 1), `dt` = 0.01 s, 60 s episodes, recorded and read back from the bag.

**Poles (Figs. 17-18)**

{poles}

![poles]({rel}/poles.png)

**Tables 3-8.** Each cell: *this study / printed (difference)*. Peaks, troughs, their times and
the rise times come from the node set's bag. Columns marked * are computed offline from the same
model (scipy `lsim` over 12 000 s open loop, 400 s closed loop, and the frequency response at
1 rad/s for the steady sinusoids), because the open loop settles over thousands of seconds
(10⁶ lock-step steps). Over each recorded episode, the node set's states differ from that offline
run by at most {open_agreement:.1e} of each state's range in open loop (the plant's step is
exact), and {closed_agreement:.1e} in closed loop, where the node set's controller holds its force
over each 10 ms sample while `lsim` feeds back continuously. Settling is the 2 % band; the rise time
is the paper's 0-100 % (first reaching the final value); where a lightly damped response has
near-equal extremes, the first is taken (as the paper does).
{tables}

## 2. The physical car

Table 1 in SI, the actuator between the masses, the road as a displacement under the tyre
(contract section 3), through the node set at dt = 1 ms: the pot-hole (0.1 m step at 0.5 s), the
speed bump (0.1 m half-sine over 0.5 s), the rough road (0.02 m at 1 Hz) and ISO 8608 class C at
20 m/s (seed 1, 20 s); for each, passive (K = 0), the paper's printed Gbest
{gbest}, Abdussalam's K {abdussalam}, a PSO-tuned K (the tuner's offline backend, the paper's
Gbest-IWM protocol on the 0.1 m pot-hole, ITSE of z1 − zr: K = [{tuned}], ITSE {tuned_itse:.6g})
and an LQR on the deflection state (Q = 1000 I, R = 1e-4). Absolute-state gains are the paper's
convention.

{physical}

### Ride on ISO 8608 class C at 20 m/s

{ride}

## 3. What reproduces, what does not, and why

- **The poles and K reproduce** to the printed 4 digits, but only on the as-published model: with
  Table 1 in SI the car's open-loop poles are {table1_poles} (a wheel hop near 9 Hz and a body
  near 1.1 Hz), not anything near the printed -0.0007 ± 0.2274j. The printed Gbest is not the
  K of the closed loop the paper plots: the K that reproduces the printed closed-loop poles is
  the LQR gain R⁻¹BᵀP of its printed P.
- **{reproduced} of the {compared} printed figures** (peaks, troughs, their times, rise and settling
  times, steady values) are within 3 % of this study's. The peaks and troughs and their times
  reproduce best (the response is what the paper plotted); the settling times do not match any
  standard band (the paper's 7000 s, 37.38 s, ... match no 1, 2 or 5 % band, only in order of
  magnitude), the open-loop steady state is printed as 6.428e-4 where the model gives
  1/k1 + 1/k2 = 6.438e-5, Table 5's DofSM trough has lost its sign, and a few extremes of the
  lightly damped open-loop rough-road response depend on which of several near-equal extremes
  one reads.
- **On the physical car** everything happens in about 100 times less time (poles 100 times faster).
  The printed Gbest and Abdussalam's K are gains for the absolute state, so they keep the body
  off the road's new level after a step unless K1 = -K3; the deflection LQR has no such offset.
  The PSO-tuned K minimises the ITSE of z1 − zr, so it makes the body follow the road: less
  travel, not necessarily a softer ride. The printed Gbest's large body-velocity gain
  (43 157 N s/m, a "skyhook" damper) works very differently on the real car than on the
  as-published one; the ride table shows what each controller trades on a random road.
"""
