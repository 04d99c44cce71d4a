"""One wording for "that value is not one of the allowed ones" (ROS-free)."""

__all__ = ['not_allowed']


def not_allowed(name: str, value, choices) -> str:
    """The reason a selector ``name = value`` was refused, listing ``choices``.

    Examples
    --------
    >>> not_allowed('profile', 'cobbles', ['flat', 'pothole'])
    "profile = 'cobbles' is not allowed; allowed: 'flat', 'pothole'"
    """
    return f'{name} = {value!r} is not allowed; allowed: ' + ', '.join(map(repr, choices))
