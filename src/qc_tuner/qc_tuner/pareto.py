"""Comfort against road holding: the weightings a Pareto sweep tunes with, the non-dominated set
of what it found, and its picture (ROS-free).

A sweep tunes the ``ride`` objective once per ``road_holding_weight`` in ``weightings(n)``
(log-spaced), measures each tuning's best gains on every road, and keeps the points no other
point beats on both the normalised Wk RMS body acceleration and the normalised RMS dynamic tyre
load (means over the roads, each over the passive car's on that road).
"""

import numpy as np

__all__ = ['dominated_by', 'normalised_pair', 'non_dominated', 'plot_front', 'weightings']

WEIGHT_RANGE = (0.01, 100.0)
"""The road-holding weights a sweep spans, log-spaced."""


def weightings(n: int) -> list:
    """``n`` >= 2 road-holding weights, log-spaced over WEIGHT_RANGE; ValueError otherwise."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ValueError(f'pareto_points = {n!r} must be 0 (no sweep) or a whole number >= 2')
    low, high = np.log10(WEIGHT_RANGE)
    return [float(w) for w in np.logspace(low, high, n)]


def normalised_pair(metrics_by_road: dict, passive: dict) -> tuple:
    """(Wk RMS, RMS dynamic tyre load), each over the passive car's on its road, averaged over
    the roads."""
    comfort = np.mean([m['wk_rms'] / passive[road]['wk_rms']
                       for road, m in metrics_by_road.items()])
    holding = np.mean([m['tyre_load_rms_ratio'] / passive[road]['tyre_load_rms_ratio']
                       for road, m in metrics_by_road.items()])
    return float(comfort), float(holding)


def non_dominated(pairs) -> list:
    """Indices of the pairs (lower is better in both) that no other pair dominates, in order;
    of equal pairs the first is kept."""
    pairs = [tuple(p) for p in pairs]
    keep = []
    for i, (a, b) in enumerate(pairs):
        dominated = any((c <= a and d <= b and (c < a or d < b)) or ((c, d) == (a, b) and j < i)
                        for j, (c, d) in enumerate(pairs) if j != i)
        if not dominated:
            keep.append(i)
    return keep


def dominated_by(pair, others: dict) -> list:
    """The names in ``others`` (``{name: (comfort, holding)}``) whose pair dominates ``pair``."""
    a, b = pair
    return [name for name, (c, d) in others.items() if c <= a and d <= b and (c < a or d < b)]


def plot_front(path: str, front, baselines: dict, families: dict = None,
               roads: str = 'the roads') -> None:
    """A PNG of the front's normalised Wk RMS against normalised RMS dynamic tyre load, with the
    baselines marked. ``front``: ``[(weight, (comfort, holding))]``; ``baselines``:
    ``{name: (comfort, holding)}``; ``families``: ``{label: [(parameter, (comfort,
    holding))]}``, a baseline design swept over one parameter, drawn as a dashed line."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5), dpi=110)
    ordered = sorted(front, key=lambda item: item[1][1])
    ax.plot([p[1][1] for p in ordered], [p[1][0] for p in ordered], 'o-', color='tab:blue',
            label='tuned (non-dominated)')
    for weight, (comfort, holding) in ordered:
        ax.annotate(f'w = {weight:.3g}', (holding, comfort), textcoords='offset points',
                    xytext=(5, 5), fontsize=8)
    markers = {'passive': ('s', 'black'), 'lqr_absolute': ('^', 'tab:red'),
               'lqr_deflection': ('v', 'tab:green')}
    for name, (comfort, holding) in baselines.items():
        marker, colour = markers.get(name, ('x', 'grey'))
        ax.plot([holding], [comfort], marker, color=colour, markersize=9, label=name)
    for (label, members), colour in zip((families or {}).items(), ('tab:purple', 'tab:brown',
                                                                    'tab:olive')):
        ordered = sorted(members, key=lambda item: item[1][1])
        ax.plot([m[1][1] for m in ordered], [m[1][0] for m in ordered], '.--', color=colour,
                label=label)
    ax.set_xlabel(f'RMS dynamic tyre load / passive (mean over {roads})')
    ax.set_ylabel('ISO 2631-1 Wk RMS body acceleration / passive')
    ax.set_title('Comfort against road holding')
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
