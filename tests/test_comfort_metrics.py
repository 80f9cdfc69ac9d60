"""ISO 2631-1 §6 metrics of stationary sines against their closed forms."""

from __future__ import annotations

import numpy as np
import pytest

import hbr.comfort as c

FS = 1000.0


def _sine(amp: float, f: float, duration: float, fs: float = FS) -> np.ndarray:
    t = np.arange(int(round(duration * fs))) / fs
    return amp * np.sin(2 * np.pi * f * t)


def test_rms_vdv_crest_factor_of_a_sine():
    amp, f, duration = 1.3, 5.0, 20.0  # whole periods; 200 samples per period hit the peak exactly
    a = _sine(amp, f, duration)
    assert c.weighted_rms(a, FS, None) == pytest.approx(amp / np.sqrt(2), rel=1e-12)
    # ∫ A⁴ sin⁴ dt over whole periods = 3/8 A⁴ T.
    assert c.vdv(a, FS, None) == pytest.approx((3 / 8 * amp**4 * duration) ** 0.25, rel=1e-12)
    assert c.crest_factor(a, FS, None) == pytest.approx(np.sqrt(2), rel=1e-12)


@pytest.mark.parametrize("f", [0.7, 1.3, 2.0])
def test_mtvv_linear_of_a_sine(f):
    # max over t0 of (1/τ)∫_{t0-τ}^{t0} A² sin²(ωt) dt = A²·(1/2 + |sin ωτ|/(2ωτ)).
    amp, tau = 0.9, 1.0
    a = _sine(amp, f, 12.0)
    w = 2 * np.pi * f
    expected = amp * np.sqrt(0.5 + abs(np.sin(w * tau)) / (2 * w * tau))
    # Discrete windows of 1000 samples: measured within 6e-7.
    assert c.mtvv(a, FS, None, tau=tau, method="linear") == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("f", [0.3, 0.7, 3.0])
def test_mtvv_exponential_of_a_sine(f):
    # Steady state of (1/τ)∫ A² sin²(ωs) e^{(s-t)/τ} ds = A²/2·(1 − Re[e^{2jωt}/(1 + 2jωτ)]),
    # whose maximum is A²/2·(1 + 1/√(1 + 4ω²τ²)); from rest the transient stays below it.
    amp, tau = 0.9, 1.0
    a = _sine(amp, f, 15.0)
    w = 2 * np.pi * f
    expected = amp * np.sqrt(0.5 * (1 + 1 / np.sqrt(1 + 4 * w**2 * tau**2)))
    assert c.mtvv(a, FS, None, tau=tau, method="exponential") == pytest.approx(expected, rel=1e-5)


def test_running_rms_of_a_constant():
    a = np.full(5000, 0.5)
    lin = c.running_rms(a, FS, 1.0, "linear")
    np.testing.assert_allclose(lin[999:], 0.5, rtol=1e-12)
    assert lin[499] == pytest.approx(0.5 * np.sqrt(0.5), rel=1e-12)  # half a window after the start
    exp = c.running_rms(a, FS, 1.0, "exponential")
    # 1 − e^{−t/τ} build-up of the mean square.
    assert exp[-1] ** 2 == pytest.approx(0.25 * (1 - np.exp(-5.0)), rel=1e-3)


def test_running_rms_takes_the_argument_order_of_mtvv_and_the_older_one():
    """(a, fs, name, tau, method) as weighted_rms/vdv/mtvv; the older (a_w, fs, tau, method, name) too."""
    a = _sine(1.0, 8.0, 5.0) * np.linspace(0.5, 1.5, 5000)  # growing: the running value is not flat
    new = c.running_rms(a, FS, "Wk", tau=0.5, method="exponential")
    assert new.max() == pytest.approx(c.mtvv(a, FS, "Wk", tau=0.5, method="exponential"), rel=1e-12)
    weighted = c.apply_weighting(a, FS, "Wk")
    np.testing.assert_array_equal(c.running_rms(weighted, FS, None, 0.5, "exponential"), new)
    np.testing.assert_array_equal(c.running_rms(a, FS, 0.5, "exponential", "Wk"), new)  # older order
    np.testing.assert_array_equal(c.running_rms(weighted, FS, 0.5, method="exponential"), new)
    np.testing.assert_array_equal(c.running_rms(weighted, FS, 1.0), c.running_rms(weighted, FS))
    with pytest.raises(ValueError, match="method"):
        c.running_rms(a, FS, "Wk", method="boxcar")


def test_weighted_mtvv_and_vdv_follow_the_weighting():
    amp, f = 1.0, 8.0
    a = _sine(amp, f, 40.0)
    g = c.weighting("Wk", f)
    m = c.signal_metrics(a, FS, "Wk")
    # The weighting starts from rest: its start transient (a few tenths of a second) is part of the signal.
    assert m.a_w == pytest.approx(g * amp / np.sqrt(2), rel=5e-3)
    assert m.vdv == pytest.approx(g * amp * (3 / 8 * 40.0) ** 0.25, rel=5e-3)
    # MTVV is a maximum, so the start transient shows: switch the sine on smoothly (10 s raised cosine).
    t = np.arange(a.size) / FS
    ramp = np.where(t < 10.0, 0.5 - 0.5 * np.cos(np.pi * t / 10.0), 1.0)
    m2 = c.signal_metrics(a * ramp, FS, "Wk")
    assert m2.mtvv == pytest.approx(g * amp / np.sqrt(2), rel=1e-3)  # 8 Hz: sin(ωτ) = 0
    assert not m.crest_flag


def test_crest_factor_above_9_is_flagged():
    rng = np.random.default_rng(3)
    a = 0.05 * rng.standard_normal(int(30 * FS))
    a[[5000, 15000, 25000]] += 8.0  # shocks
    m = c.signal_metrics(a, FS, None)
    assert m.crest_factor > 9 and m.crest_flag
    assert m.mtvv_ratio > 1.5 and m.vdv_ratio > 1.75  # §6.3.3 criteria also say "use the additional methods"
    d = m.to_dict()
    assert d["crest_flag"] is True and d["vdv"] == m.vdv and d["mtvv"] == m.mtvv


def test_metrics_bad_input():
    with pytest.raises(ValueError, match="at least 1 s is needed"):
        c.mtvv(np.ones(500), FS, None)
    with pytest.raises(ValueError, match="method must be one of 'linear', 'exponential'"):
        c.running_rms(np.ones(2000), FS, method="boxcar")
    with pytest.raises(ValueError, match="tau must be"):
        c.mtvv(np.ones(2000), FS, None, tau=0.0)
    for tau, shown in (("1", r"'1' \(str\)"), (True, r"True \(bool\)")):  # numbers only, as elsewhere
        with pytest.raises(ValueError, match=rf"^tau must be a finite integration time > 0 s .*got {shown}"):
            c.signal_metrics(np.ones(2000), FS, None, tau=tau)
    with pytest.raises(ValueError, match="at least 2 are needed"):
        c.vdv(np.ones(1), FS, None)
    with pytest.raises(ValueError, match="0 sample"):
        c.weighted_rms([], FS, "Wk")
    with pytest.raises(ValueError, match=r"non-finite value\(s\) \(NaN or inf\)"):
        c.vdv(np.array([1.0, np.inf, 0.0]), FS, None)
    with pytest.raises(ValueError, match="fs must be"):
        c.vdv(np.ones(100), float("nan"), None)
    with pytest.raises(ValueError, match="too low"):
        c.vdv(np.ones(100), 100.0, "Wk")
    with pytest.raises(ValueError, match="weighting must be one of"):
        c.vdv(np.ones(1000), FS, "Wq")


def test_signal_check_refuses_what_it_always_refused():
    # check_signal reads a float array's finiteness and peak from its extremes; every other input goes
    # through finite_array as before.
    from hbr.comfort._checks import MAX_ABS, check_signal

    x = np.sin(np.linspace(0.0, 20.0, 2000))
    assert check_signal(x, "a") is x  # a float history is taken as it is
    for bad in (np.nan, np.inf, -np.inf):
        y = x.copy()
        y[1234] = bad
        with pytest.raises(ValueError, match=r"^a contains 1 non-finite value\(s\).*flat index 1234"):
            check_signal(y, "a")
    for peak in (2 * MAX_ABS, -2 * MAX_ABS):  # the largest |value|, either sign
        y = x.copy()
        y[7] = peak
        with pytest.raises(ValueError, match=r"^a holds \|values\| up to 2e\+30 m/s²"):
            check_signal(y, "a")
    assert check_signal(np.full(3, MAX_ABS), "a").size == 3
    assert check_signal(np.ma.masked_array([1.0, 2.0]), "a").__class__ is np.ndarray  # not a subclass
    assert check_signal([1, 2, 3], "a").dtype == np.float64
    with pytest.raises(ValueError, match="got a scalar 1.5"):
        check_signal(np.float64(1.5), "a")
    with pytest.raises(ValueError, match="at least 2 are needed"):
        check_signal(np.empty(0), "a")
