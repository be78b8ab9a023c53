"""The shared checks of numbers read from YAML and the command line."""

import math

import pytest
from hylos_description.values import finite, positive


@pytest.mark.parametrize('value', [None, 'fast', [1.0], True, math.nan, math.inf])
def test_finite_refuses_what_is_not_a_finite_number_and_names_the_key(value):
    with pytest.raises(ValueError, match=r'^trajectory\.speed: '):
        finite(value, 'trajectory.speed')


@pytest.mark.parametrize('value', [0, -0.1, '-2'])
def test_positive_refuses_zero_and_negatives(value):
    with pytest.raises(ValueError, match='must be positive'):
        positive(value, 'duration')


def test_numbers_and_numeric_strings_pass_as_floats():
    assert finite('-1.5', 'x') == -1.5 and finite(3, 'x') == 3.0
    assert positive('0.08', 'speed') == 0.08
