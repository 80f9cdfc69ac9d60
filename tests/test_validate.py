"""The shared input-check vocabulary (hbr._validate): accepted numbers, refused look-alikes, messages
that name the parameter, the value and what is allowed."""

from __future__ import annotations

import numpy as np
import pytest

from hbr import _validate as check


@pytest.mark.parametrize("good", [2, 2.5, np.int64(2), np.float32(2.5), np.array(2.0), np.uint8(3)])
def test_number_accepts_python_and_numpy_scalars(good):
    assert check.positive("speed_kmh", good, "km/h") == pytest.approx(float(good))


@pytest.mark.parametrize(
    "bad", ["36", None, True, np.bool_(True), float("nan"), float("inf"), -np.inf, 1 + 2j, [1.0], 10**400]
)
def test_number_refuses_lookalikes_naming_parameter_value_and_unit(bad):
    with pytest.raises(ValueError, match=r"^speed_kmh must be a positive finite number in km/h, got ") as e:
        check.positive("speed_kmh", bad, "km/h")
    assert len(str(e.value)) < 250  # one readable line, even for a 400-digit int


def test_bounds_and_kinds():
    assert check.unit_interval("friction", 0) == 0.0
    assert check.unit_interval("friction", 1) == 1.0
    with pytest.raises(ValueError, match=r"^friction must be a finite number in \[0, 1\], got 1.5"):
        check.unit_interval("friction", 1.5)
    assert check.non_negative("lead_in", 0.0, "m") == 0.0
    with pytest.raises(ValueError, match="^lead_in must be a non-negative"):
        check.non_negative("lead_in", -1e-300, "m")
    assert check.integer("lane", np.int16(3), lo=1, hi=6) == 3
    for bad in (3.0, True, "3", 0, 7):
        with pytest.raises(ValueError, match=r"^lane must be an integer in 1..6"):
            check.integer("lane", bad, lo=1, hi=6)
    assert check.boolean("contact_loss", np.bool_(False)) is False
    with pytest.raises(ValueError, match="^contact_loss must be true or false, got 1"):
        check.boolean("contact_loss", 1)
    with pytest.raises(ValueError, match=r"^mesh must be one of 'a', 'b'; got \['a'\]"):
        check.choice("mesh", ["a"], ("a", "b"))


def test_seed():
    ss = np.random.SeedSequence(5)
    assert check.seed("seed", ss) is ss
    assert check.seed("seed", np.int64(2)) == 2
    for bad in (-1, 1.0, True, "1", None):
        with pytest.raises(ValueError, match="^seed must be a non-negative integer"):
            check.seed("seed", bad)
    assert check.seed("seed", None, allow_none=True) is None


def test_finite_array():
    a = check.finite_array("z", [1, 2, 3], "m", ndim=1, min_size=2)
    assert a.dtype == float and a.tolist() == [1.0, 2.0, 3.0]
    with pytest.raises(ValueError, match="^z must be an array .*; complex values are not allowed"):
        check.finite_array("z", np.array([1 + 1j, 2]))
    with pytest.raises(ValueError, match="^z must be an array .*; complex values are not allowed"):
        check.finite_array("z", [1, 2j])
    with pytest.raises(
        ValueError, match=r"^z contains 1 non-finite value\(s\) \(NaN or inf\), first at flat index 1"
    ):
        check.finite_array("z", [0.0, np.nan])
    with pytest.raises(ValueError, match=r"^points must have shape \(n, 3\), got shape \(4, 2\)"):
        check.finite_array("points", np.zeros((4, 2)), shape=(None, 3))
    with pytest.raises(ValueError, match="^z must be an array of finite real numbers, got a string"):
        check.finite_array("z", "1,2")
    with pytest.raises(ValueError, match="^z must be an array of finite real numbers, got dtype bool"):
        check.finite_array("z", [True, False])
    with pytest.raises(ValueError, match="^z must be an array of finite real numbers"):
        check.finite_array("z", [[1.0], [1.0, 2.0]])  # ragged
    with pytest.raises(ValueError, match=r"^z must hold at least 2 value\(s\), got 0"):
        check.finite_array("z", [], min_size=2)


def test_label():
    assert check.label("name", "front row") == "front row"
    for bad in ("a/b", "a\\b", "", "tab\there", "x" * 65, 5, None):
        with pytest.raises(ValueError, match="^name must be"):
            check.label("name", bad)


def test_all_finite_sees_every_non_finite_value():
    x = np.linspace(-1e300, 1e300, 1001)  # finite, though its sum of squares overflows
    assert check.all_finite(x) and check.all_finite(np.empty(0)) and check.all_finite(np.zeros((3, 4)))
    for bad in (np.nan, np.inf, -np.inf):
        for where in (0, 500, 1000):
            y = x.copy()
            y[where] = bad
            assert not check.all_finite(y)
            assert not check.all_finite(y.reshape(7, 143))
            with pytest.raises(ValueError, match=rf"^x contains 1 non-finite value\(s\).*flat index {where}"):
                check.finite_array("x", y)
    y = np.zeros((4, 5))
    y[2, 3] = np.nan
    assert not check.all_finite(y.T)  # any layout
