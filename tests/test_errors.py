"""The one integer test and the checks of ifproc.errors, and the fields their errors carry."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from ifproc.errors import ConfigError, IfprocError, InputError, as_int, need_int, need_number


@pytest.mark.parametrize("v", [0, -3, 2**70, np.int8(-5), np.int64(7), np.uint64(2**63), np.intp(1)])
def test_integers_numpy_s_too_are_integers(v):
    assert as_int(v) == int(v) and type(as_int(v)) is int


@pytest.mark.parametrize("v", [True, False, np.True_, np.False_, 1.0, np.float64(2.0), "3", None, [1], 1 + 0j])
def test_bools_floats_and_the_rest_are_not(v):
    assert as_int(v) is None


def test_need_int_returns_a_python_int_and_refuses_bools():
    assert type(need_int(np.int32(5), "x", 0, 9)) is int
    with pytest.raises(ConfigError, match=r"^x: True must be an integer in \[0, 9\]$"):
        need_int(True, "x", 0, 9)
    with pytest.raises(ConfigError) as e:
        need_int(np.True_, "x", 0, 9)
    assert str(e.value) == f"x: {np.True_!r} must be an integer in [0, 9]"


@pytest.mark.parametrize(
    "lo, hi, shown",
    [(0, 9, " in [0, 9]"), (1, None, " >= 1"), (None, 9, " <= 9"), (None, None, "")],
)
def test_need_int_names_the_bounds_it_has(lo, hi, shown):
    with pytest.raises(ConfigError) as e:
        need_int(1.5, "n", lo, hi)
    assert str(e.value) == f"n: 1.5 must be an integer{shown}"


@pytest.mark.parametrize(
    "v, lo, hi, kw, shown",
    [
        (float("nan"), 0, 1, {}, " in [0, 1]"),
        (0.0, 0, 1, {"lo_open": True}, " in (0, 1]"),
        (1.0, 0, 1, {"hi_open": True}, " in [0, 1)"),
        (-1.0, 0, None, {}, " >= 0"),
        (0.0, 0, None, {"lo_open": True}, " > 0"),
        (True, None, None, {}, ""),
        ("0.5", 0, 1, {}, " in [0, 1]"),
    ],
)
def test_need_number_refuses_non_finite_bools_strings_and_out_of_range(v, lo, hi, kw, shown):
    with pytest.raises(ConfigError) as e:
        need_number(v, "f", lo, hi, **kw)
    assert str(e.value) == f"f: {v!r} must be a finite number{shown}"


def test_need_number_takes_numpy_scalars_and_ints_as_floats():
    assert need_number(np.float32(0.5), "f", 0, 1) == 0.5 and type(need_number(np.int64(1), "f", 0, 1)) is float


def test_the_error_carries_field_value_and_reason():
    with pytest.raises(InputError) as e:
        need_int(-1, "start_sample", 0, 10, error=InputError)
    err = e.value
    assert (err.field, err.value, err.why) == ("start_sample", -1, "must be an integer in [0, 10]")
    assert str(err) == "start_sample: -1 must be an integer in [0, 10]"


def test_renamed_names_the_caller_s_field_without_reading_the_message():
    class OtherError(IfprocError):
        pass

    err = ConfigError("is wrong: very", field="a: b", value="x: y")  # colons in every part
    again = err.renamed("scenario.a", OtherError)
    assert type(again) is OtherError and again.field == "scenario.a" and again.value == "x: y"
    assert str(again) == "scenario.a: 'x: y' is wrong: very"
    assert str(err.renamed("f", why="other")) == "f: 'x: y' other"
    assert str(ConfigError("plain text")) == "plain text" and ConfigError("plain text").field is None
    assert str(ConfigError("why", field="f")) == "f: why"  # no value given: none shown


def test_a_field_error_survives_pickling():  # sweeps send errors between processes
    err = pickle.loads(pickle.dumps(ConfigError("must be odd", field="n", value=4)))
    assert (str(err), err.field, err.value, err.why) == ("n: 4 must be odd", "n", 4, "must be odd")
