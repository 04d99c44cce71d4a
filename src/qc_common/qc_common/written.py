"""Numbers in what the programs say, as a person writes them: ``%g`` with six significant
digits (``1500``, ``0.000630957``, ``[291.616, 2918.83]``), never a float's seventeen digits.
The values themselves (result files, parameters) keep every digit; this is for text only."""

__all__ = ['written']


def written(value, digits: int = 6) -> str:
    """``value`` (a number, or a list or tuple of them) as text of ``digits`` significant
    digits."""
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(written(v, digits) for v in value) + ']'
    return f'{value:.{digits}g}'
