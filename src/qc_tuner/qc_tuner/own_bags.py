"""The bags a tuning records (its best episodes', its validation episodes'), told apart from
a user's: a tuning stopped while it recorded is continued with ``resume:=true``, which must
replace what it had begun, and never a bag someone else made at that path.

- The best episodes' bag is the tuning's if its ``metadata.yaml`` names the tuning's result
  in ``custom_data`` (``qc.tuner.result``, as ``record_best`` starts the recorder), or, when
  the recorder was stopped before it wrote ``metadata.yaml``, if the recorder's log the
  tuning keeps beside it (``<bag>.record.log``) is there.
- The validation bag is written by the worker's plant (``record_bag``) right after the best
  episodes' bag, so it is the tuning's if that one is and it is a plant's bag (its
  ``custom_data`` names the plant's topics, or it was never closed).
"""

import os
import shutil

from qc_common.startup import BadInput

__all__ = ['RESULT_KEY', 'check_tuning_bags', 'clear_tuning_bag', 'recorder_log']

RESULT_KEY = 'qc.tuner.result'
"""``custom_data`` key of the best episodes' bag: the result file of the tuning that made it."""
_PLANT_KEY = 'qc.plant.record_topics'


def recorder_log(bag: str) -> str:
    """The log of the recorder of ``bag``, kept beside it."""
    return f'{bag}.record.log'


def _custom_data(bag: str):
    """The bag's ``custom_data``, or None if it has no ``metadata.yaml`` (never closed)."""
    from qc_bag.bag_reader import open_bag

    if not os.path.isfile(os.path.join(bag, 'metadata.yaml')):
        return None
    try:
        return open_bag(bag).custom_data
    except ValueError:
        return {}  # unreadable: nobody can say whose it is


def _best_is_ours(bag: str, output: str) -> bool:
    custom = _custom_data(bag)
    if custom is None:
        return os.path.isfile(recorder_log(bag))
    named = custom.get(RESULT_KEY)
    return named is not None and (named == output
                                  or os.path.abspath(named) == os.path.abspath(output))


def _validation_is_ours(bag: str) -> bool:
    custom = _custom_data(bag)
    return custom is None or _PLANT_KEY in custom


def check_tuning_bags(options) -> list:
    """The bags a resumed tuning replaces (``[]`` without ``resume``); BadInput for a bag at
    the tuning's paths that it did not make, or that it made when not resuming, saying what to
    do. Paths that do not exist are left to ``check_output``."""
    best, validation = options.best_episode_bag, options.validation_bag
    replaced = []
    if os.path.isdir(best):
        if not _best_is_ours(best, options.output):
            raise BadInput(f'best_episode_bag {best!r} exists already and is not this '
                           f'tuning\'s (its custom_data does not name {options.output}); '
                           'move it, or choose another path with best_episode_bag:=PATH')
        if not options.resume:
            raise BadInput(f'best_episode_bag {best!r} exists already, from a tuning with '
                           f'output {options.output}: continue that tuning with '
                           'resume:=true (it records the bag again), or choose another path '
                           'with best_episode_bag:=PATH')
        replaced.append(best)
    if os.path.isdir(validation) and options.validation_seeds and options.backend != 'offline':
        if not (replaced and _validation_is_ours(validation)):
            raise BadInput(f'validation_bag {validation!r} exists already and is not this '
                           'tuning\'s; move it, or choose another path with '
                           'validation_bag:=PATH')
        replaced.append(validation)
    return replaced


def clear_tuning_bag(bag: str) -> bool:
    """Remove ``bag`` (a bag ``check_tuning_bags`` found to be the tuning's) and what the
    tuning kept beside it; True if there was one."""
    if not os.path.isdir(bag):
        return False
    shutil.rmtree(bag)
    for beside in (recorder_log(bag), f'{bag}.qos_overrides.yaml'):
        if os.path.isfile(beside):
            os.remove(beside)
    return True
