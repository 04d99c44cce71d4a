"""The one reader of the tuner's result file (YAML; written by ``qc_tuner.results``), for the
tuner, the main job and the report alike."""

import yaml

__all__ = ['read_result']


def read_result(path: str) -> dict:
    """A result file the tuner wrote; ValueError naming the file if it is not one."""
    try:
        with open(path, encoding='utf-8') as f:
            result = yaml.safe_load(f)
        if not isinstance(result, dict) or (len(result['best_gains'] or ()) != 4
                                            and not result.get('best_parameters')):
            raise ValueError('no best_gains or best_parameters')
    except (OSError, yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        raise ValueError(f'{path!r} is not a tuner result: {exc}') from None
    return result
