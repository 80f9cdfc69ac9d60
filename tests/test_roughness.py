"""Verification of hbr.roughness against independent oracles.

Oracles used here, none of them hbr code: the periodogram computed in this file (numpy rfft with its
own one-sided normalisation) and the analytic band integrals of Gd; the coherence of an isotropic
surface by numerical Fourier quadrature of its 2-D spectrum; the exact response of a discrete moving
average; the Golden Car frequency response derived by hand from its equations of motion; the ST/PR
matrices published with ASTM E1926 (Sayers 1995) for dx = 0.25 m; a plain per-sample recursion.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate

import hbr
import hbr.cli
from hbr import roughness as r

DX = 0.05
OCTAVES = np.geomspace(0.011, 2.83, 9)  # 8 bands of one octave (ratio 2.0009) spanning the ISO band


def band_integral(lo, hi, gd_n0, w=2.0, n0=0.1):
    """∫ Gd(n0)(n/n0)^-w dn, written out here (not hbr's helper)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return gd_n0 * n0**w * (hi ** (1 - w) - lo ** (1 - w)) / (1 - w)


def periodogram(z, dx):
    """One-sided periodogram (n cycles/m, P m³) of rows of z: P_k = 2·dx·|Z_k|²/N (0 < k < N/2)."""
    n_pts = z.shape[-1]
    zk = np.fft.rfft(z, axis=-1)
    n = np.arange(zk.shape[-1]) / (n_pts * dx)
    return n, 2.0 * dx * np.abs(zk) ** 2 / n_pts


def ensemble_octave_error_db(method, length, seeds=20, road_class="C", **kw):
    """Ensemble mean periodogram averaged over each octave vs the band average of Gd, in dB."""
    acc = np.zeros(len(OCTAVES) - 1)
    count = 0
    for s in range(seeds):
        p = r.iso8608(road_class, length, DX, seed=s, method=method, **kw)
        n, pw = periodogram(p.z, DX)
        dn = n[1]
        for b in range(len(acc)):
            sel = (n >= OCTAVES[b]) & (n < OCTAVES[b + 1])
            acc[b] += pw[:, sel].sum() * dn / (OCTAVES[b + 1] - OCTAVES[b])
        count += p.tracks
    target = band_integral(OCTAVES[:-1], OCTAVES[1:], r.GD_N0[road_class]) / np.diff(OCTAVES)
    return 10.0 * np.log10(acc / count / target)


# ---------------------------------------------------------------- classes


def test_class_table_is_iso_geometric_means():
    expected = dict(zip("ABCDEFGH", [16, 64, 256, 1024, 4096, 16384, 65536, 262144], strict=True))
    for c, v in expected.items():
        assert r.GD_N0[c] == pytest.approx(v * 1e-6, rel=1e-15)
    assert r.N0 == 0.1 and r.WAVINESS == 2.0 and r.BAND == (0.011, 2.83)
    assert r.class_range("C") == pytest.approx((128e-6, 512e-6))
    assert r.class_of(127.9e-6) == "B" and r.class_of(128.1e-6) == "C"
    assert r.class_of(1e-9) == "A" and r.class_of(10.0) == "H"


# ---------------------------------------------------------------- synthesis: spectrum and r.m.s.


@pytest.mark.parametrize(
    ("length", "model"),
    # a fast DFT length, one truncated from a longer DFT, and the coherent right track (random moduli)
    [(1000.0, "independent"), (1001.3, "independent"), (1000.0, "coherent")],
)
def test_fit_ensemble_psd_within_1db_in_every_octave(length, model):
    err = ensemble_octave_error_db("fit", length, track_model=model)
    print(f"FIT {length} m {model} octave errors (dB): {np.round(err, 3)}")
    assert np.all(np.abs(err) < 1.0), err
    assert np.max(np.abs(err)) < 0.35  # measured: 0.17 dB (1000 m), 0.30 dB (1001.3 m), lowest octave


def test_sine_ensemble_psd_error_measured():
    err = ensemble_octave_error_db("sine", 1000.0, track_model="independent")
    print(f"sine 1000 m octave errors (dB): {np.round(err, 3)}")
    # Measured 0.18 dB max (lowest octaves); bound documented in docs/roughness.md.
    assert np.max(np.abs(err)) < 0.5, err


def test_welch_psd_within_1db_of_gd():
    acc = np.zeros(len(OCTAVES) - 1)
    for s in range(20):
        n, g = r.psd(r.iso8608("C", 1000.0, DX, seed=s))
        for b in range(len(acc)):
            sel = (n >= OCTAVES[b]) & (n < OCTAVES[b + 1])
            acc[b] += g[:, sel].mean()
    target = band_integral(OCTAVES[:-1], OCTAVES[1:], r.GD_N0["C"]) / np.diff(OCTAVES)
    err = 10 * np.log10(acc / 20 / target)
    assert np.all(np.abs(err) < 1.0), err  # measured: 0.43 dB max (lowest octave, Hann leakage)


def test_welch_psd_integrates_to_variance_of_a_sinusoid():
    x = np.arange(40000) * DX
    z = 0.003 * np.sin(2 * np.pi * 0.37 * x + 0.4)
    n, g = r.psd(z, DX)
    assert np.sum(g) * (n[1] - n[0]) == pytest.approx(0.003**2 / 2, rel=0.01)
    assert n[np.argmax(g)] == pytest.approx(0.37, abs=n[1])


@pytest.mark.parametrize("method", ["fit", "sine"])
def test_rms_equals_band_integral(method):
    sigma2 = band_integral(0.011, 2.83, r.GD_N0["B"])
    ms = [np.mean(r.iso8608("B", 1000.0, DX, seed=s, method=method).z ** 2) for s in range(20)]
    assert math.sqrt(np.mean(ms)) == pytest.approx(math.sqrt(sigma2), rel=0.03)


def test_fit_integral_sampling_is_exact_per_realisation_and_point_sampling_is_riemann_sum():
    # The left track of a periodic FIT profile carries exactly Σ A_k²/2 (Parseval).
    sigma2 = band_integral(0.011, 2.83, r.GD_N0["D"])
    p = r.iso8608("D", 100.0, DX, seed=3)
    assert p.dft_length == p.x.size
    assert np.mean(p.z[0] ** 2) == pytest.approx(sigma2, rel=1e-9)
    # Paper's literal form: Gd at the DFT frequency times dn, i.e. the Riemann sum of lines 0.02..2.83.
    q = r.iso8608("D", 100.0, DX, seed=3, sampling="point")
    k = np.arange(2, 284)
    riemann = np.sum(r.GD_N0["D"] * (k * 0.01 / 0.1) ** -2.0 * 0.01)
    assert np.mean(q.z[0] ** 2) == pytest.approx(riemann, rel=1e-9)
    assert riemann / sigma2 < 0.75  # why "integral" is the default: 100 m loses > 25 % of the variance


def test_custom_gd_and_waviness():
    p = r.iso8608(None, 1000.0, DX, seed=1, gd_n0=100e-6, waviness=2.5, tracks=1)
    assert p.road_class is None and p.gd_n0 == 100e-6 and p.waviness == 2.5
    n, pw = periodogram(p.z, DX)
    sel = (n > 0.02) & (n < 2.5)
    expected = 100e-6 * (n[sel] / 0.1) ** -2.5
    # Bins away from the band edges: mean of Gd over the bin, within 0.1 % of Gd at its centre.
    assert np.allclose(pw[0, sel], expected, rtol=2e-3)
    c = r.classify(p)
    assert c.waviness_fit == pytest.approx(2.5, abs=0.05)
    assert c.gd_n0_fit == pytest.approx(100e-6, rel=0.1)


# ---------------------------------------------------------------- seeds and tracks


def test_seeds_reproduce_and_differ():
    a = r.iso8608("C", 200.0, DX, seed=7)
    b = r.iso8608("C", 200.0, DX, seed=7)
    c = r.iso8608("C", 200.0, DX, seed=8)
    assert np.array_equal(a.z, b.z) and a.seed == 7
    assert not np.allclose(a.z, c.z)
    for method in ("fit", "sine"):
        s1 = r.iso8608("C", 200.0, DX, seed=7, method=method, track_model="independent")
        s2 = r.iso8608("C", 200.0, DX, seed=7, method=method, track_model="coherent")
        one = r.iso8608("C", 200.0, DX, seed=7, method=method, tracks=1)
        assert np.array_equal(s1.z[0], s2.z[0]) and np.array_equal(one.z[0], s1.z[0])
        assert not np.allclose(s1.z[0], s1.z[1])
    same = r.iso8608("C", 200.0, DX, seed=7, track_model="identical")
    assert np.array_equal(same.z[0], same.z[1])
    fresh = r.iso8608("C", 200.0, DX, seed=None)
    assert np.array_equal(r.iso8608("C", 200.0, DX, seed=fresh.seed).z, fresh.z)
    ss = np.random.SeedSequence(11).spawn(2)[1]
    assert np.array_equal(r.iso8608("C", 200.0, DX, seed=ss).z, r.iso8608("C", 200.0, DX, seed=ss).z)
    assert not np.allclose(r.iso8608("C", 200.0, DX, seed=ss).z, r.iso8608("C", 200.0, DX, seed=11).z)


@pytest.mark.parametrize("w", [2.0, 2.5, 3.0])
def test_coherence_equals_isotropic_surface_integral(w):
    # Isotropic 2-D spectrum S(κ) ∝ κ^-(w+1): γ(n) = ∫S(√(n²+m²))cos(2πmB)dm / ∫S(√(n²+m²))dm.
    b = 1.8
    for n in (0.005, 0.03, 0.1, 0.3, 0.6):
        f = lambda m, n=n: (n * n + m * m) ** (-(w + 1) / 2)  # noqa: E731
        cut = 20.0 * n  # the peak near m = 0 on a finite interval, the oscillating tail by QAWF
        num = scipy.integrate.quad(f, 0, cut, weight="cos", wvar=2 * np.pi * b, limit=200)[0]
        num += scipy.integrate.quad(f, cut, np.inf, weight="cos", wvar=2 * np.pi * b)[0]
        den = scipy.integrate.quad(f, 0, np.inf)[0]
        assert r.coherence(n, b, w) == pytest.approx(num / den, abs=1e-9)
    assert r.coherence(0.0, b) == 1.0


def test_ensemble_track_coherence_matches_model():
    b, seeds, length = 1.8, 40, 1000.0
    edges = np.geomspace(0.011, 1.0, 13)
    cross = np.zeros(12)
    p0 = np.zeros(12)
    p1 = np.zeros(12)
    weight_gamma = np.zeros(12)
    count = np.zeros(12)
    for s in range(seeds):
        p = r.iso8608("C", length, DX, seed=s, track_distance=b)
        zk = np.fft.rfft(p.z, axis=-1)
        n = np.arange(zk.shape[-1]) / (p.x.size * DX)
        for i in range(12):
            sel = (n >= edges[i]) & (n < edges[i + 1])
            cross[i] += np.sum((zk[0, sel] * np.conj(zk[1, sel])).real)
            p0[i] += np.sum(np.abs(zk[0, sel]) ** 2)
            p1[i] += np.sum(np.abs(zk[1, sel]) ** 2)
            if s == 0:
                count[i] = sel.sum()
                # Expected normalised cross-spectrum over the band: Σ A_k² γ_k / Σ A_k² (A_k² ∝ n_k^-2).
                a2 = n[sel] ** -2.0
                g = [
                    scipy.integrate.quad(
                        lambda m, nn=nn: (nn * nn + m * m) ** -1.5,
                        0,
                        np.inf,
                        weight="cos",
                        wvar=2 * np.pi * b,
                    )[0]
                    * nn**2
                    for nn in n[sel]
                ]
                weight_gamma[i] = np.sum(a2 * np.array(g)) / np.sum(a2)
    est = cross / np.sqrt(p0 * p1)
    # Standard error of the estimator: √((1-γ²)/(2K)) for K = seeds × bins independent phase pairs.
    se = np.sqrt((1 - weight_gamma**2) / (2 * seeds * count))
    assert np.all(np.abs(est - weight_gamma) < 4 * se + 0.01), (est, weight_gamma, se)
    ind = r.iso8608("C", length, DX, seed=1, track_model="independent")
    zk = np.fft.rfft(ind.z, axis=-1)
    c = np.sum((zk[0] * np.conj(zk[1])).real) / np.sqrt(
        np.sum(np.abs(zk[0]) ** 2) * np.sum(np.abs(zk[1]) ** 2)
    )
    assert abs(c) < 0.2


# ---------------------------------------------------------------- tyre enveloping


def test_enveloping_is_the_moving_average_response():
    raw = r.iso8608("E", 500.0, DX, seed=2, tracks=1)
    env = r.iso8608("E", 500.0, DX, seed=2, tracks=1, contact_length=0.2)
    m = 5  # 2·round(0.2/0.1)+1
    assert env.contact_length == pytest.approx(m * DX)
    n, p_raw = periodogram(raw.z, DX)
    _, p_env = periodogram(env.z, DX)
    h = np.ones_like(n) / m
    for j in range(1, m // 2 + 1):  # centred window: (1/m)Σ_j e^{-2πinjdx} = (1 + 2Σcos(2πnjdx))/m
        h += 2.0 * np.cos(2 * np.pi * n * j * DX) / m
    sel = p_raw[0] > 0
    assert np.allclose(p_env[0, sel], p_raw[0, sel] * h[sel] ** 2, rtol=1e-8, atol=1e-30)
    # The time-domain envelope() of the raw profile agrees away from the two ends (periodic profile).
    td = r.envelope(raw, 0.2)
    assert np.allclose(td.z[0, m:-m], env.z[0, m:-m], rtol=0, atol=1e-12)
    assert raw.contact_length is None  # off by default


# ---------------------------------------------------------------- classification


@pytest.mark.parametrize("cls", list("ABCDEFGH"))
def test_classify_recovers_class(cls):
    c = r.classify(r.iso8608(cls, 1000.0, DX, seed=5))
    assert c.road_class == cls
    assert c.gd_n0 == pytest.approx(r.GD_N0[cls], rel=0.1)
    assert c.waviness_fit == pytest.approx(2.0, abs=0.1)


def test_classify_near_class_limits():
    # 1.7x the B mean is still B; 2.4x is C (limits at 2x). Four tracks' worth of profile for precision.
    assert r.classify(r.iso8608(None, 2000.0, DX, seed=1, gd_n0=1.7 * 64e-6)).road_class == "B"
    assert r.classify(r.iso8608(None, 2000.0, DX, seed=1, gd_n0=2.4 * 64e-6)).road_class == "C"


# ---------------------------------------------------------------- IRI


def test_golden_car_discretisation_matches_published_sayers_matrices():
    # ASTM E1926 / Sayers (1995) ST and PR for dx = 0.25 m at 80 km/h.
    st_pub = np.array(
        [
            [0.9966071, 0.01091514, -0.002083274, 0.0003190145],
            [-0.5563044, 0.9438768, -0.8324718, 0.05064701],
            [0.02153176, 0.002126763, 0.7508714, 0.008221888],
            [3.335013, 0.3376467, -39.12762, 0.4347564],
        ]
    )
    pr_pub = np.array([0.005476107, 1.388776, 0.2275968, 35.79262])
    st, pr = r.discrete_golden_car(0.25)
    assert np.allclose(st, st_pub, rtol=2e-6, atol=1e-9)
    # PR[0] is printed as 0.005476107; 40-digit mpmath gives 0.0054762056 (a transcription slip).
    assert np.allclose(pr[1:], pr_pub[1:], rtol=2e-6)
    assert pr[0] == pytest.approx(pr_pub[0], rel=3e-5)


def test_iri_zero_for_flat_and_constant_slope():
    x = np.arange(4000) * DX
    assert r.iri(np.zeros_like(x), DX) == pytest.approx(0.0, abs=1e-12)
    assert r.iri(0.7 + 0.03 * x, DX) == pytest.approx(0.0, abs=1e-9)
    assert r.iri(-0.02 * x, 0.25) == pytest.approx(0.0, abs=1e-9)


def golden_car_h(omega):
    """(Zs − Zu)/Zr of the Golden Car, derived by hand from its equations (per unit sprung mass):
    s²Zs = −(cs + k2)(Zs − Zu);  μs²Zu = (cs + k2)(Zs − Zu) − k1(Zu − Zr)
    ⇒ (Zs − Zu)/Zr = −s²k1 / [(μs² + k1)(s² + cs + k2) + s²(cs + k2)]."""
    k1, k2, c, mu = 653.0, 63.3, 6.0, 0.15
    s = 1j * omega
    return -(s**2) * k1 / ((mu * s**2 + k1) * (s**2 + c * s + k2) + s**2 * (c * s + k2))


@pytest.mark.parametrize("wavelength", [1.0, 2.0, 5.0, 18.0, 40.0])
def test_iri_of_sinusoid_matches_frequency_response(wavelength):
    # Steady state: żs − żu = ω|H(jω)|·a'·sin(...), a' = a·|sinc| of the 0.25 m average; mean |sin| = 2/π;
    # IRI = (1/L)∫|żs − żu|dt = (2/π)·|H|·a'·κ (κ = 2π/λ, ω = κv), in m/km ×1000.
    # 8 km at 12.5 mm: the start transient (∝ 1/L) and the sample-and-hold error (∝ dx²) stay < 0.12 %.
    a, dx, v = 0.002, 0.0125, 80 / 3.6
    n_per = int(round(8000.0 / wavelength))
    x = np.arange(int(round(n_per * wavelength / dx)) + 1) * dx
    z = a * np.sin(2 * np.pi * x / wavelength)
    kappa = 2 * np.pi / wavelength
    smooth = abs(math.sin(kappa * 0.25 / 2) / (kappa * 0.25 / 2))
    expected = 1000.0 * (2 / np.pi) * abs(golden_car_h(kappa * v)) * a * smooth * kappa
    assert r.iri(z, dx) == pytest.approx(expected, rel=2e-3)  # measured max 0.11 % (40 m)


def test_iri_of_random_profile_matches_spectral_prediction():
    # y = zs' − zu' is a linear filter of the slope; the slope PSD is (2πn)²·Gd(n)·sinc²(n·0.25 m) and
    # the filter gain |H(j2πnv)|. A FIT profile is a sum of many random-phase lines, so y is close to
    # Gaussian and E|y| = sqrt(2/π)·σ_y with σ_y² = ∫ |H|²·(2πn)²·Gd·sinc² dn over the band.
    v, gd_n0 = 80 / 3.6, r.GD_N0["C"]

    def integrand(n):
        return (
            (2 * np.pi * n) ** 2
            * gd_n0
            * (n / 0.1) ** -2.0
            * np.sinc(n * 0.25) ** 2
            * abs(golden_car_h(2 * np.pi * n * v)) ** 2
        )

    var = scipy.integrate.quad(integrand, 0.011, 2.83, limit=400, points=[1.24 / v, 10.76 / v])[0]
    expected = 1000.0 * math.sqrt(2 / math.pi) * math.sqrt(var)  # 8.69 m/km for class C
    got = r.iri(r.iso8608("C", 10000.0, DX, seed=0))
    assert np.allclose(got, expected, rtol=0.01), (got, expected)  # measured: within 0.3 %


def test_iri_vectorised_equals_plain_recursion():
    p = r.iso8608("C", 100.0, 0.1, seed=4, tracks=1)
    z = p.z[0]
    st, pr = r.discrete_golden_car(0.1)
    base = 2  # round(0.25/0.1)
    slope = (z[base:] - z[:-base]) / (base * 0.1)
    s0 = (z[110] - z[0]) / 11.0
    state = np.array([s0, 0.0, s0, 0.0])
    acc = 0.0
    for u in slope:
        state = st @ state + pr * u
        acc += abs(state[0] - state[2])
    assert r.iri(z, 0.1) == pytest.approx(1000.0 * acc / slope.size, rel=1e-10)
    assert np.allclose(r.iri(p), [r.iri(z, 0.1)])


# ---------------------------------------------------------------- files, figures, CLI


def test_save_and_load_roundtrip(tmp_path):
    p = r.iso8608("B", 100.0, DX, seed=1)
    path = p.to_csv(tmp_path / "p.csv")
    q = r.load_profile(path)
    assert q.tracks == 2 and q.dx == pytest.approx(DX)
    assert np.allclose(q.z, p.z, rtol=1e-10, atol=1e-15)
    # The '#' lines bring the recipe back: the file says what it is.
    for name in (
        "road_class",
        "gd_n0",
        "waviness",
        "band",
        "method",
        "seed",
        "track_model",
        "track_distance",
    ):
        assert getattr(q, name) == getattr(p, name), name
    spawned = r.iso8608("C", 100.0, DX, seed=np.random.SeedSequence(5).spawn(2)[1], contact_length=0.2)
    q2 = r.load_profile(spawned.to_csv(tmp_path / "s.csv"))
    assert (q2.seed, q2.spawn_key, q2.contact_length) == (
        spawned.seed,
        spawned.spawn_key,
        spawned.contact_length,
    )
    assert r.load_profile(path, dx=0.1).method == "measured"  # resampled: no longer that profile
    mixed = tmp_path / "mixed.csv"  # comments and blank lines among the rows, ';' separators
    mixed.write_text("# a measured road\nx;z\n0;0.001\n\n# gap\n0.5;0.002\n1.0;0.0\n")
    qm = r.load_profile(mixed)
    assert qm.method == "measured" and np.array_equal(qm.z[0], [0.001, 0.002, 0.0]) and qm.dx == 0.5
    plain = tmp_path / "plain.txt"
    np.savetxt(plain, np.column_stack([p.x + 5.0, p.z[0]]))  # no header, whitespace, x offset
    q1 = r.load_profile(plain)
    assert q1.tracks == 1 and q1.x[0] == pytest.approx(5.0)


def test_profile_repr_is_short():
    assert repr(r.iso8608("B", 100.0, DX, seed=1)) == (
        "Profile(class B, fit, seed 1, 2 track(s) x 2000 samples, dx 0.05 m, x 0..99.95 m)"
    )


def test_load_resamples_nonuniform_when_dx_given(tmp_path):
    x = np.sort(np.concatenate([[0.0, 20.0], np.random.default_rng(0).uniform(0, 20, 300)]))
    path = tmp_path / "nu.csv"
    np.savetxt(path, np.column_stack([x, 0.01 * x]), delimiter=",", header="x,z", comments="")
    with pytest.raises(ValueError, match="dx="):
        r.load_profile(path)
    q = r.load_profile(path, dx=0.1)
    assert q.x.size == 201 and np.allclose(q.z[0], 0.01 * q.x)


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("x,z\n0,0\n0.1,nan\n0.2,0\n", r"^z .*non-finite"),
        ("0,0\nnan,0\n0.2,0\n", r"^x: non-finite"),
        ("0,0\n0.2,0\n0.1,0\n", r"^x: not strictly increasing"),
        ("0,0\n0.1,0\n0.1,0\n", r"^x: not strictly increasing"),
        ("0,0,0,0\n0.1,0,0,0\n", r"^columns: .*4 column"),
        ("0\n0.1\n", r"^columns: .*1 column"),
        ("0,0\n0.1,0,1\n", r"^columns: "),
        ("x,z\n0,0\n0.1,0\nx,z\n", r"line 4 is not numeric"),
        (
            "# hbr road profile; units: metres\n# seed = one\nx,z\n0,0\n0.1,0\n",
            r"'# seed = one' is not a valid",
        ),
        ("x,z\n", r"no data rows"),
    ],
)
def test_load_profile_bad_input(tmp_path, content, match):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(ValueError, match=match):
        r.load_profile(path)


def test_plots(tmp_path):
    from matplotlib.figure import Figure

    p = r.iso8608("C", 200.0, DX, seed=1)
    for fn in (r.plot, r.plot_profile, r.plot_psd):
        out = tmp_path / f"{fn.__name__}.png"
        fig = fn(p, path=out)
        assert isinstance(fig, Figure)
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert isinstance(r.plot(r.load_profile(p.to_csv(tmp_path / "m.csv"))), Figure)


def test_plot_of_a_generated_csv_keeps_its_class_and_target(tmp_path, monkeypatch):
    """``hbr roughness plot`` of a file ``hbr roughness generate`` wrote: the title names the class, the
    target Gd(n0), method and seed, and the target Gd(n) line is the class's (from the CSV's metadata)."""
    from hbr.roughness import _plot

    out = tmp_path / "p.csv"
    argv = ["roughness", "generate", "--class", "C", "--length", "200", "--seed", "4", "--out", str(out)]
    assert hbr.cli.main(argv) == 0
    figures = []
    monkeypatch.setattr(r, "plot", lambda *a, **k: figures.append(_plot.plot(*a, **k)) or figures[-1])
    assert hbr.cli.main(["roughness", "plot", str(out), "--out", str(tmp_path / "p.png")]) == 0
    (fig,) = figures
    top, psd = fig.axes
    assert top.get_title() == "ISO 8608 class C, Gd(n0) = 256e-6 m³, fit, seed 4"
    labels = psd.get_legend_handles_labels()[1]
    (target,) = [ln for ln in psd.lines if ln.get_label() == "target Gd(n)"]
    n = target.get_xdata()
    np.testing.assert_allclose(target.get_ydata(), 256e-6 * (n / 0.1) ** -2.0, rtol=1e-12)
    assert any(t.startswith("1/3-octave, class C") for t in labels)


def test_cli_generate_classify_plot_iri(tmp_path, capsys):
    out = tmp_path / "p.csv"
    argv = ["roughness", "generate", "--class", "D", "--length", "500", "--dx", "0.05", "--seed", "1"]
    assert hbr.cli.main([*argv, "--out", str(out)]) == 0
    q = r.load_profile(out)
    assert np.allclose(q.z, r.iso8608("D", 500.0, 0.05, seed=1).z, rtol=1e-10, atol=1e-15)
    capsys.readouterr()
    assert hbr.cli.main(["roughness", "classify", str(out)]) == 0
    assert "class D" in capsys.readouterr().out
    assert hbr.cli.main(["roughness", "classify", str(out), "--json"]) == 0
    import json

    assert json.loads(capsys.readouterr().out)["road_class"] == "D"
    assert hbr.cli.main(["roughness", "plot", str(out), "--out", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").stat().st_size > 1000
    assert hbr.cli.main(["roughness", "iri", str(out)]) == 0
    assert "m/km" in capsys.readouterr().out
    sine = tmp_path / "s.csv"
    args = ["--gd-n0", "100e-6", "--waviness", "2.2", "--method", "sine", "--tracks", "1"]
    assert hbr.cli.main(["roughness", "generate", *args, "--length", "200", "--out", str(sine)]) == 0
    assert r.load_profile(sine).tracks == 1
    # bad input: a clean message naming the parameter, exit code 2
    assert hbr.cli.main(["roughness", "generate", "--class", "Q", "--out", str(tmp_path / "x.csv")]) == 2
    assert "road_class" in capsys.readouterr().err


# ---------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"road_class": "Z"}, r"^road_class must be one of 'A', 'B', .*'H'; got 'Z'"),
        ({"road_class": 3}, r"^road_class must be one of .*; got 3"),
        ({"road_class": None}, r"^road_class=None: give gd_n0"),
        ({"gd_n0": 1e-4}, r"^gd_n0=.*either road_class or gd_n0"),
        ({"road_class": None, "gd_n0": -1.0}, r"^gd_n0 must be a positive finite number in m\^3, got -1.0"),
        ({"length": 0.0}, r"^length must be a positive finite number in m, got 0.0"),
        ({"length": -5.0}, r"^length must be .*got -5.0"),
        ({"dx": 0.0}, r"^dx must be a positive finite number in m, got 0.0"),
        ({"dx": -0.1}, r"^dx must be .*got -0.1"),
        ({"dx": 0.2}, r"^dx=0.2 m is too coarse .* need dx < 0.176"),
        ({"length": 50.0}, r"^length=50.0 m is too short .* n_min = 0.011 .* 90.9"),
        ({"method": "spline"}, r"^method must be one of 'fit', 'sine'; got 'spline'"),
        (
            {"track_model": "mirror"},
            r"^track_model must be one of 'coherent', 'independent', 'identical'; got 'mirror'",
        ),
        ({"sampling": "mid"}, r"^sampling must be one of .*; got 'mid'"),
        ({"tracks": 3}, r"^tracks must be an integer in 1..2, got 3"),
        ({"tracks": True}, r"^tracks must be an integer in 1..2, got True"),
        ({"band": (2.0, 1.0)}, r"^band must have n_min < n_max \(cycles/m\), got \(2.0, 1.0\)"),
        ({"waviness": 0.0}, r"^waviness must be a PSD exponent in \(0, 10\], got 0.0"),
        ({"track_distance": 0.0}, r"^track_distance must be .*got 0.0"),
        ({"contact_length": -0.2}, r"^contact_length must be .*got -0.2"),
        ({"seed": -1}, r"^seed must be a non-negative integer, None or a numpy SeedSequence, got -1"),
        ({"seed": 1.5}, r"^seed must be a non-negative integer, None or a numpy SeedSequence, got 1.5"),
        ({"method": "sine", "n_waves": 0}, r"^n_waves must be an integer >= 1, got 0"),
    ],
)
def test_iso8608_bad_input(kwargs, match):
    args = {"road_class": "B", "length": 100.0, "dx": 0.05} | kwargs
    with pytest.raises(ValueError, match=match):
        r.iso8608(args.pop("road_class"), args.pop("length"), args.pop("dx"), **args)


def test_analysis_bad_input():
    with pytest.raises(ValueError, match=r"^dx: required"):
        r.psd(np.zeros(100))
    with pytest.raises(ValueError, match=r"^z contains 100 non-finite"):
        r.iri(np.array([0.0, np.nan] * 100), 0.1)
    with pytest.raises(ValueError, match=r"^z: profile .* too short for the IRI"):
        r.iri(np.zeros(50), 0.1)
    with pytest.raises(ValueError, match=r"^dx must be .*got -1"):
        r.iri(np.zeros(500), -1)
    with pytest.raises(ValueError, match=r"^road_class must be one of .*; got 'X'"):
        r.class_range("X")
    with pytest.raises(ValueError, match=r"^profile: zero PSD"):
        r.classify(np.zeros(20000), 0.05)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"dx": 0.0}, r"^dx must be a positive finite number in m, got 0.0"),
        ({"dx": 0.2}, r"^x must be uniformly spaced at dx = 0.2 m; x\[1\] - x\[0\] = 0.1 m"),
        ({"x": [0.0, 0.1, 0.3, 0.4]}, r"^x must be uniformly spaced at dx = 0.1 m; x\[2\] - x\[1\] = 0.2 m"),
        ({"x": [], "z": []}, r"^x must hold at least 2 value\(s\), got 0"),
        ({"z": [0.0, np.nan, 0.0, 0.0]}, r"^z contains 1 non-finite value"),
        ({"z": np.zeros(4, complex)}, r"^z must be an array .*complex values are not allowed"),
        ({"z": np.zeros(3)}, r"^z: shape \(1, 3\) does not match x of shape \(4,\)"),
    ],
)
def test_inconsistent_profiles_are_refused(kwargs, match):
    args = {"x": np.arange(4) * 0.1, "z": np.zeros(4), "dx": 0.1} | kwargs
    with pytest.raises(ValueError, match=match):
        r.Profile(**args)


def test_offset_profiles_stay_valid():
    p = r.Profile(x=1234.5 + np.arange(10000) * 0.05, z=np.zeros(10000), dx=0.05)
    assert p.dx == 0.05


def test_iri_refuses_coarse_sampling_instead_of_returning_nan():
    with pytest.raises(ValueError, match=r"^dx must be at most 0.3 m for the IRI.*got 30 m"):
        r.iri(np.zeros(100), 30.0)


def test_sizes_and_exponents_that_cannot_be_computed_are_refused_by_name():
    with pytest.raises(
        MemoryError,
        match=r"^out of memory: a profile of length 1e\+12 m at dx 0.05 m would need .* GB .*shorten length",
    ):
        r.iso8608("B", 1e12, 0.05)
    with pytest.raises(ValueError, match=r"^waviness must be a PSD exponent in \(0, 10\], got 1e\+300"):
        r.iso8608("B", 1000.0, 0.05, waviness=1e300)
    assert np.all(np.isfinite(r.iso8608("B", 200.0, 0.05, waviness=3.5, seed=1).z))


def test_fit_lines_are_cached_per_spectrum_not_per_seed():
    # The FIT lines (frequencies, amplitudes, coherence) are computed once per spectrum and kept; a
    # realisation still depends on its seed only, and another spectrum gets its own lines.
    from hbr import roughness

    a = roughness.iso8608("B", 130.0, 0.05, seed=3, track_distance=1.9)
    other = roughness.iso8608("B", 130.0, 0.05, seed=3, track_distance=1.2)
    b = roughness.iso8608("B", 130.0, 0.05, seed=3, track_distance=1.9)
    c = roughness.iso8608("B", 130.0, 0.05, seed=4, track_distance=1.9)
    assert a.z.tobytes() == b.z.tobytes()
    assert np.array_equal(other.z[0], a.z[0]) and not np.array_equal(other.z[1], a.z[1])
    assert not np.array_equal(c.z, a.z)
    d = roughness.iso8608("D", 130.0, 0.05, seed=3, track_distance=1.9)
    assert np.allclose(d.z, a.z * 4.0, rtol=1e-12, atol=0.0)  # class D: Gd(n0) 16x B's, same phases
