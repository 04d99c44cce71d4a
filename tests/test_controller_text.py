"""How the report names a run's controller: the law it ran, with the parameters that law reads
(a preview_lq run's unused ``gains`` are not shown as its design)."""

from qc_analysis.controller_text import describe_controller

GAINS = [291.61646579058123, 2913.8830847645795, -21333.364166387895, -1885.3936417893922]
WEIGHTS = [712.2472812360742, 4814.346601665569, 4.601535444640281e-06]
RECORDED = {'gains': GAINS, 'state_convention': 'deflection', 'ride_weights': WEIGHTS,
            'mpc_horizon': 50, 'mpc_travel_limit': 0.15, 'sh_add_crossover': 2.0}


def test_state_feedback_is_its_convention_and_gains():
    assert describe_controller({**RECORDED, 'law': 'state_feedback'}) == \
        'deflection, K = [291.6, 2914, -2.133e+04, -1885]'
    # a recording from before laws existed: state feedback, the contract's default convention
    assert describe_controller({'gains': [0.0, 0.0, 0.0, 0.0]}) == \
        'absolute, K = [0, 0, 0, 0]'


def test_the_laws_that_design_from_the_car_show_their_weights_not_the_gains():
    text = describe_controller({**RECORDED, 'law': 'preview_lq'})
    assert text == 'preview_lq, ride_weights = [712.2, 4814, 4.602e-06]'
    assert describe_controller({**RECORDED, 'law': 'mpc'}) == \
        'mpc, ride_weights = [712.2, 4814, 4.602e-06], horizon 50 steps, travel limit 0.15 m'
    assert 'K =' not in text


def test_the_damper_laws():
    assert describe_controller({**RECORDED, 'law': 'sh_add'}) == 'sh_add, crossover 2 Hz'
    assert describe_controller({**RECORDED, 'law': 'add'}) == 'add'


def test_nothing_recorded():
    assert describe_controller({}) == 'not recorded'
