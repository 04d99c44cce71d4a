"""What a run's controller was, in a few words, from its recorded parameters (ROS-free): the
law it ran and the parameters that law reads, not the ones it ignores (a ``preview_lq`` run
still has ``gains``, which it does not use)."""

__all__ = ['describe_controller']


def _numbers(values) -> str:
    return '[' + ', '.join(f'{value:.4g}' for value in values) + ']'


def describe_controller(parameters: dict) -> str:
    """``parameters`` (the controller node's, as recorded) as a report says them, e.g.
    ``deflection, K = [291.6, 2914, -2.133e+04, -1885]`` or
    ``preview_lq, ride_weights = [712.2, 4814, 4.602e-06]``; 'not recorded' without any."""
    law = parameters.get('law', 'state_feedback')
    if law == 'state_feedback':
        gains = parameters.get('gains')
        if gains is None:
            return 'not recorded'
        return f'{parameters.get("state_convention", "absolute")}, K = {_numbers(gains)}'
    if law in ('preview_lq', 'mpc'):
        text = f'{law}, ride_weights = {_numbers(parameters.get("ride_weights", ()))}'
        if law == 'mpc':
            text += (f', horizon {parameters.get("mpc_horizon")} steps, travel limit '
                     f'{parameters.get("mpc_travel_limit", 0.0):g} m')
        return text
    if law == 'sh_add':
        return f'sh_add, crossover {parameters.get("sh_add_crossover", 0.0):g} Hz'
    return str(law)
