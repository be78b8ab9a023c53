"""Numbers read from YAML files and the command line (hylos.yaml, scenarios, campaigns),
checked the same way for every reader: a ValueError that names the key."""

import math


def finite(value, key: str) -> float:
    """``value`` as a finite float; a boolean (YAML's ``yes``) is not a number."""
    if isinstance(value, bool):
        raise ValueError(f'{key}: expected a number, got {value!r}')
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{key}: expected a number, got {value!r}') from None
    if not math.isfinite(number):
        raise ValueError(f'{key}: must be finite, got {value!r}')
    return number


def positive(value, key: str) -> float:
    """``value`` as a positive finite float."""
    number = finite(value, key)
    if number <= 0.0:
        raise ValueError(f'{key}: must be positive, got {value!r}')
    return number
