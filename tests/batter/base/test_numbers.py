"""Numbers people write: ASCII decimals, not every form Python's int and float read."""

import math

import pytest

from batter.base.errors import BatterError
from batter.base.numbers import decimal_float, decimal_int
from batter.play.evaluate import parse_seeds
from batter.play.observations import parse_observations


@pytest.mark.parametrize("text", ["1_0", "١٢", "１２", "0x10", "1e3", "", " ", "+", "1.5"])
def test_what_is_no_decimal_integer(text):
    with pytest.raises(ValueError):
        decimal_int(text)


@pytest.mark.parametrize("text", ["1_0.5", "١.٥", "0x1p3", "1e", ".", "e3", "1,5", "--1"])
def test_what_is_no_decimal_number(text):
    with pytest.raises(ValueError):
        decimal_float(text)


def test_what_reads_as_python_reads_it():
    assert decimal_int(" -12 ") == -12 and decimal_int("+0") == 0
    for text in ("1.5", "-.5", "2.", "1e-3", "+3E+2", " 7 "):
        assert decimal_float(text) == float(text)
    assert math.isinf(decimal_float("-inf")) and math.isnan(decimal_float("NaN"))


def test_seeds_and_observations_take_decimals_only():
    with pytest.raises(BatterError):
        parse_seeds("١:٣")
    with pytest.raises(BatterError, match="is not a number"):
        parse_observations("shot,stroke,t,ball_x,ball_y,ball_z\na,s,1_0,0,0,0\n", "o.csv")


@pytest.mark.parametrize(
    "cells, why", [("0,0,-5", "ball_z -5 is outside"), ("0,12,0.1", "ball_y 12")]
)
def test_an_observation_off_the_field_is_refused(cells, why):
    with pytest.raises(BatterError, match=why):
        parse_observations(f"shot,stroke,t,ball_x,ball_y,ball_z\na,s,0.1,{cells}\n", "o.csv")
