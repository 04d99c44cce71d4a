"""The designs a tuned one must beat (ROS-free): one module a baseline, each a ``Baseline``
(``qc_tuner.baselines.base``), fixed (passive, the plain LQRs) or fitted to the tuning's own
objective, on its roads, limits and car (skyhook, Hrovat's comfort LQR, the preview LQ on a car
with look-ahead, the semi-active dampers on a car with one). The tuner measures
every one of ``BASELINES`` on the training and validation roads as it measures the tuned
design.

    fits = fit_designs(FITTED, spec, design_cost, skyhook_bounds)
    designs = baseline_designs(vehicle, fits)    # {name: (gains, state_convention)}

A new baseline is one module with a ``Baseline`` subclass and one line in ``BASELINES``.
"""

from qc_tuner.baselines.base import Baseline
from qc_tuner.baselines.comfort_lqr import ComfortLqr
from qc_tuner.baselines.damper_laws import Add, ShAdd
from qc_tuner.baselines.laws import is_law
from qc_tuner.baselines.passive import Passive
from qc_tuner.baselines.plain_lqr import PlainLqr
from qc_tuner.baselines.preview_lq import PreviewLq
from qc_tuner.baselines.semi_active import FixedDamping, Groundhook, Hybrid, SkyhookPassive
from qc_tuner.baselines.skyhook import Skyhook

__all__ = ['BASELINES', 'FITTED', 'LQR_BASELINES', 'Baseline', 'baseline_designs',
           'design_parameters', 'fit_designs', 'fitted_for']

BASELINES = {baseline.name: baseline for baseline in (
    Passive(), PlainLqr('absolute'), PlainLqr('deflection'), Skyhook(), ComfortLqr(),
    PreviewLq(sees_ahead=False), PreviewLq(sees_ahead=True), FixedDamping(), Groundhook(),
    Hybrid(), SkyhookPassive(), Add(), ShAdd())}
FITTED = tuple(name for name, baseline in BASELINES.items() if baseline.fitted)
"""The fitted baselines (the seed designs among them are fitted before a tuning that they
seed)."""
LQR_BASELINES = tuple(name for name, baseline in BASELINES.items()
                      if isinstance(baseline, PlainLqr))
"""The plain LQRs: ``compare`` names the better one (``best_lqr``)."""


def fitted_for(spec) -> tuple:
    """The fitted baselines that are designs to beat on ``spec``'s car."""
    return tuple(name for name in FITTED if BASELINES[name].applies(spec))


def baseline_designs(vehicle, fitted: dict = None) -> dict:
    """``{name: (gains (4,), state_convention)}`` of the fixed BASELINES for ``vehicle``, and
    of the ``fitted`` ones (``{name: fit}``, ``fit_designs``), if any."""
    designs = {name: (baseline.design(vehicle), baseline.state_convention)
               for name, baseline in BASELINES.items() if not baseline.fitted}
    for name, fit in (fitted or {}).items():
        designs[name] = (fit['gains'] if is_law(fit['state_convention'])
                         else list(fit['gains']), fit['state_convention'])
    return designs


def design_parameters(name: str, fitted: dict = None) -> dict:
    """What baseline ``name`` is designed with: its fit's parameters, or a fixed design's."""
    if name in (fitted or {}):
        return dict(fitted[name]['parameters'])
    return dict(BASELINES[name].parameters) if name in BASELINES else {}


def fit_designs(names, spec, design_cost, skyhook_bounds, log=print,
                coarse: bool = False) -> dict:
    """``{name: fit}`` of the fitted baselines in ``names``, each fitted with
    ``design_cost(designs)`` on the episode ``spec``'s car; ``coarse``: fewer points (each over
    DDS costs an episode per road)."""
    fits = {}
    for name, baseline in BASELINES.items():
        if not baseline.fitted or name not in names:
            continue
        fits[name] = baseline.fit(spec, design_cost, skyhook_bounds, coarse)
        parameters = ', '.join(f'{k} {v:.4g}' for k, v in fits[name]['parameters'].items()) \
            or 'nothing to fit'
        log(f'fitted {name}: {parameters}; cost {fits[name]["cost"]:.6g}')
    return fits
