"""Checks of a tuner's result file."""

import numpy as np

from qc_tuner.offline import offline_itse


def assert_scored_once_and_as_offline(result, spec, count):
    names = [e['name'] for e in result['episodes']]
    assert len(names) == count and len(set(names)) == count
    middleware = np.array([e['itse'] for e in result['episodes']])
    offline = offline_itse(spec, [e['gains'] for e in result['episodes']])
    assert np.isfinite(middleware).all()
    np.testing.assert_allclose(middleware, offline, rtol=1e-9)
