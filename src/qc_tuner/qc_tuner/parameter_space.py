"""What the swarm searches with ``tune``: any double parameters of any nodes (ROS-free).

Each entry of the tuner's ``tune`` parameter is ``NODE:PARAM[INDEX]:LOW:HIGH[:log]``: the
parameter ``PARAM`` of node ``NODE`` (resolved in each worker set's namespace), one entry of it
if it is a double array, searched between ``LOW`` and ``HIGH``; ``log`` searches log10 of it, so
that a weight spanning decades (an LQR's Q and R) is searched evenly over its decades.

    space = ParameterSpace.parse(['/my_ctrl:c_sky:0:1e5'])
    space = space.with_base({('my_ctrl', 'c_sky'): 1500.0})    # the node's values at start
    space.requests([2000.0])    # {'my_ctrl': {'c_sky': 2000.0}}: one set_parameters per node
"""

from collections import Counter
from dataclasses import dataclass, replace
import math
import re
import sys

from qc_common.ros_names import node_path_problem

__all__ = ['ParameterSpace', 'TuneEntry', 'parameter_problem']

_ENTRY = re.compile(r'^(?P<node>/?[A-Za-z_~][A-Za-z0-9_/~]*):(?P<param>[A-Za-z_][A-Za-z0-9_.]*)'
                    r'(\[(?P<index>[0-9]+)\])?:(?P<low>[^:]+):(?P<high>[^:]+)(?P<log>:log)?$')
FORM = 'NODE:PARAM[INDEX]:LOW:HIGH[:log], e.g. /controller:lqr_r:1e-10:1e-2:log'


@dataclass(frozen=True)
class TuneEntry:
    """One tuned value: ``node``'s parameter ``parameter`` (its ``index`` if an array),
    between ``low`` and ``high``, searched on a log10 scale if ``log``."""

    node: str          # relative to the worker set's namespace, no leading '/'
    parameter: str
    index: int = None
    low: float = 0.0
    high: float = 1.0
    log: bool = False

    @classmethod
    def parse(cls, text: str) -> 'TuneEntry':
        """The entry ``text`` stands for; ValueError naming it and the form allowed."""
        match = _ENTRY.match(str(text).strip())
        if match is None:
            raise ValueError(f'tune entry {text!r} is not of the form {FORM}')
        node = match['node'].strip('/')
        if not node or '//' in node:
            raise ValueError(f'tune entry {text!r} names no node: {FORM}')
        problem = node_path_problem(node)
        if problem:
            raise ValueError(f'tune entry {text!r}: /{node} is not a ROS node name: {problem}')
        try:
            low, high = float(match['low']), float(match['high'])
        except ValueError:
            raise ValueError(f'tune entry {text!r}: LOW and HIGH must be numbers') from None
        if not (math.isfinite(low) and math.isfinite(high)) or low >= high:
            raise ValueError(f'tune entry {text!r}: LOW {match["low"]} must be below HIGH '
                             f'{match["high"]}, both finite')
        if not math.isfinite(high - low):  # a swarm's steps and spreads are of HIGH - LOW
            raise ValueError(f'tune entry {text!r}: HIGH - LOW overflows a double; the range '
                             f'must be at most {sys.float_info.max:g} wide')
        if match['log'] and low <= 0.0:
            raise ValueError(f'tune entry {text!r}: a log scale needs LOW > 0, not {low:g}')
        index = int(match['index']) if match['index'] is not None else None
        return cls(node, match['param'], index, low, high, bool(match['log']))

    @property
    def key(self) -> str:
        """``/NODE:PARAM[INDEX]``, as the result and the log name it."""
        return f'/{self.node}:{self.parameter}' + (f'[{self.index}]' if self.index is not None
                                                   else '')

    def to_search(self, value: float) -> float:
        return math.log10(value) if self.log else float(value)

    def from_search(self, position: float) -> float:
        return float(10.0 ** position) if self.log else float(position)


def parameter_problem(entry: TuneEntry, described) -> str:
    """'' or why ``entry`` cannot be tuned on a node whose parameter is ``described``: None
    (the node has no such parameter) or ``(type name, value)`` with the type one of
    ``double``, ``double_array`` or any other rcl_interfaces type's name."""
    where = f'tune entry {entry.key}'
    if described is None:
        return f'{where}: node /{entry.node} has no parameter {entry.parameter!r}'
    kind, value = described
    if kind == 'double':
        if entry.index is not None:
            return f'{where}: {entry.parameter!r} is a double, not an array: drop [INDEX]'
        return ''
    if kind == 'double_array':
        if entry.index is None:
            return (f'{where}: {entry.parameter!r} is an array of {len(value)} doubles: name '
                    'the entry to tune, [0] .. ' f'[{len(value) - 1}]')
        if entry.index >= len(value):
            return (f'{where}: index {entry.index} is out of range: {entry.parameter!r} has '
                    f'{len(value)} entries ([0] .. [{len(value) - 1}])')
        return ''
    return (f'{where}: {entry.parameter!r} is a {kind} parameter; tune takes double and '
            'double array parameters only')


@dataclass(frozen=True)
class ParameterSpace:
    """The ``tune`` entries as a search space: a position holds one value per entry (log10
    of it for a ``log`` entry); ``base`` holds each tuned parameter's value on the first
    worker at start (``{(node, parameter): float or tuple}``), into which a candidate's values
    of an array's entries are put."""

    entries: tuple
    base: tuple = ()   # ((node, parameter, value), ...) sorted, so the settings compare

    @classmethod
    def parse(cls, texts) -> 'ParameterSpace':
        entries = tuple(TuneEntry.parse(text) for text in texts)
        counts = Counter(entry.key for entry in entries)
        twice = sorted(key for key, count in counts.items() if count > 1)
        if twice:
            raise ValueError(f'tune names {", ".join(twice)} more than once')
        by_index = {(e.node, e.parameter) for e in entries if e.index is not None}
        for entry in entries:
            if entry.index is None and (entry.node, entry.parameter) in by_index:
                raise ValueError(f'tune names {entry.key} both whole and by index')
        return cls(entries)

    @property
    def dimensions(self) -> int:
        return len(self.entries)

    @property
    def nodes(self) -> tuple:
        """The tuned nodes, each once, in the entries' order."""
        return tuple(dict.fromkeys(entry.node for entry in self.entries))

    def bounds(self) -> tuple:
        """``(lower, upper)`` of the search (log10 of a ``log`` entry's)."""
        return (tuple(e.to_search(e.low) for e in self.entries),
                tuple(e.to_search(e.high) for e in self.entries))

    def with_base(self, base: dict) -> 'ParameterSpace':
        """This space with the tuned parameters' values at start (``{(node, parameter):
        value}``)."""
        rows = tuple(sorted((node, name, float(value) if isinstance(value, (int, float))
                             else tuple(map(float, value)))  # a list, an array('d')...
                            for (node, name), value in base.items()))
        return replace(self, base=rows)

    def base_values(self) -> list:
        """Each entry's value at start (``with_base``)."""
        base = {(node, name): value for node, name, value in self.base}
        return [base[(e.node, e.parameter)] if e.index is None
                else base[(e.node, e.parameter)][e.index] for e in self.entries]

    def position_of(self, values) -> list:
        """The search position of one value per entry (a ``seed_parameters``)."""
        values = [float(v) for v in values]
        if len(values) != self.dimensions:
            raise ValueError(f'seed_parameters = {values} must hold {self.dimensions} '
                             f'values, one per tune entry')
        for entry, value in zip(self.entries, values):
            if not entry.low <= value <= entry.high:
                raise ValueError(f'seed_parameters: {value:g} for {entry.key} is outside '
                                 f'[{entry.low:g}, {entry.high:g}]')
        return [entry.to_search(value) for entry, value in zip(self.entries, values)]

    def values_of(self, position) -> list:
        """The value of each entry at search ``position``."""
        return [entry.from_search(p) for entry, p in zip(self.entries, position)]

    def requests(self, position) -> dict:
        """``{node: {parameter: value}}`` that set search ``position`` (arrays whole, their
        other entries as at start)."""
        return self.requests_of(self.values_of(position))

    def requests_of(self, values) -> dict:
        """``requests`` of one value per entry (``base_values()``: the set as at start)."""
        base = {(node, name): value for node, name, value in self.base}
        out = {}
        for entry, value in zip(self.entries, values):
            values = out.setdefault(entry.node, {})
            if entry.index is None:
                values[entry.parameter] = value
            else:
                array = list(values.get(entry.parameter, base[(entry.node, entry.parameter)]))
                array[entry.index] = value
                values[entry.parameter] = array
        return out

    def described(self, position) -> dict:
        """``{'/NODE:PARAM': value}`` of ``position``, for the result (arrays whole)."""
        return {f'/{node}:{name}': value for node, values in self.requests(position).items()
                for name, value in values.items()}

    def to_dict(self) -> dict:
        """The settings' account (``TuningSettings.to_dict``)."""
        return {'tune': [entry.key + f':{entry.low!r}:{entry.high!r}' + (':log' if entry.log
                                                                       else '')
                         for entry in self.entries],
                'tune_base': {f'/{node}:{name}': list(value) if isinstance(value, tuple)
                              else value for node, name, value in self.base}}
