"""Synthesis of ISO 8608 random road profiles: the Fourier inverse transform (FIT) method and the
random-phase sine-wave superposition, one or two wheel tracks.

Both methods build, for a set of spatial frequencies n_i (cycles/m), a cosine of amplitude
A_i = sqrt(2·P_i) with P_i the variance (m²) Gd carries near n_i, and a random phase. FIT puts the
n_i on the DFT grid and sums with one inverse FFT; the sine method puts one line at a random place in
each of ``n_waves`` equal intervals of the band and sums the lines directly. docs/roughness.md derives
the normalisation.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import scipy.fft
import scipy.special

from hbr import _validate as check
from hbr._memory import check_fits
from hbr.roughness._iso import (
    BAND,
    GD_N0,
    N0,
    WAVINESS,
    check_band,
    check_class,
    gd,
    gd_integral,
)
from hbr.roughness._profile import Profile, moving_average_length, moving_average_response

METHODS = ("fit", "sine")
TRACK_MODELS = ("coherent", "independent", "identical")
SAMPLINGS = ("integral", "point")
TRACK_DISTANCE = 1.8
"""Default distance between the two wheel tracks, m (a bus: about 1.8–2.0 m)."""


def coherence(n: np.ndarray | float, track_distance: float, waviness: float = WAVINESS) -> np.ndarray:
    """Coherence γ(n) of two parallel tracks ``track_distance`` (m) apart on an isotropic surface.

    For a homogeneous isotropic random surface whose track PSD is Gd(n) ∝ n^-w, the cross-spectral
    density of two parallel tracks divided by Gd(n) is (Kamash & Robson 1978; Dodds & Robson 1973)

        γ(n) = 2^(1-ν)/Γ(ν) · x^ν · K_ν(x),   ν = w/2,  x = 2π·n·B,

    K_ν the modified Bessel function of the second kind (w = 2: γ = x·K_1(x)). γ is real, 1 at n = 0
    and decreases monotonically to 0. ``n`` in cycles/m.
    """
    b = check.positive("track_distance", track_distance, "m")
    w = _check_waviness(waviness)
    nu = w / 2.0
    x = 2.0 * np.pi * np.abs(np.asarray(n, dtype=float)) * b
    with np.errstate(invalid="ignore", over="ignore"):
        if nu == 1.0:
            kx = scipy.special.k1(x)
        else:
            kx = scipy.special.kv(nu, x)
        g = 2.0 ** (1.0 - nu) / math.gamma(nu) * x**nu * kx
    g = np.where(x == 0.0, 1.0, g)
    return np.clip(np.nan_to_num(g, nan=0.0), 0.0, 1.0)


def _check_waviness(waviness: object) -> float:
    """ISO 8608's exponent w: 2 for the classes; measured roads lie within about 1.5–3.5. Values
    beyond (0, 10] overflow the PSD integrals (1e300 once raised OverflowError)."""
    return check.number("waviness", waviness, lo=0.0, lo_open=True, hi=10.0, what="a PSD exponent in (0, 10]")


def _seed_sequences(seed: object) -> tuple[int, tuple[int, ...], list[np.random.SeedSequence]]:
    """Three independent streams from one seed: [shared (sine-line positions), track 0, track 1]."""
    seed = check.seed("seed", seed, allow_none=True)
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    entropy = root.entropy
    key = tuple(root.spawn_key)
    # Children built explicitly (not root.spawn) so the same seed always gives the same streams.
    kids = [np.random.SeedSequence(entropy, spawn_key=key + (i,), pool_size=root.pool_size) for i in range(3)]
    return int(entropy), key, kids  # type: ignore[arg-type]


def _phasors(rng: np.random.Generator, k: int) -> np.ndarray:
    theta = rng.random(k) * (2.0 * np.pi)
    out = np.empty(k, dtype=complex)
    out.real = np.cos(theta)
    out.imag = np.sin(theta)
    return out


def _coherence_terms(n: np.ndarray, distance: float, waviness: float) -> tuple[np.ndarray, np.ndarray]:
    """γ and √(1-γ²) of the lines ``n`` (read-only)."""
    g = coherence(n, distance, waviness)
    rest = np.sqrt(1.0 - g * g)
    g.setflags(write=False)
    rest.setflags(write=False)
    return g, rest


def _track_coefficients(
    amp: np.ndarray, n: np.ndarray, tracks: int, model: str, distance: float, waviness: float, kids: list,
    terms: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:  # fmt: skip
    """Complex line coefficients (tracks, K): A·ξ_left, and for the right track A·(γ ξ_L + √(1-γ²) ξ_R).
    ``terms``: γ and √(1-γ²) of ``n`` when known (:func:`_coherence_terms`)."""
    k = amp.size
    xi_left = _phasors(np.random.default_rng(kids[1]), k)
    coeff = np.empty((tracks, k), dtype=complex)
    coeff[0] = amp * xi_left
    if tracks == 2:
        if model == "identical":
            coeff[1] = coeff[0]
        else:
            xi_right = _phasors(np.random.default_rng(kids[2]), k)
            if model == "independent":
                coeff[1] = amp * xi_right
            else:
                g, rest = _coherence_terms(n, distance, waviness) if terms is None else terms
                coeff[1] = amp * (g * xi_left + rest * xi_right)
    return coeff


def _line_power(lo, hi, centre, gd_n0, w, n0, sampling):
    if sampling == "integral":
        return np.maximum(gd_integral(lo, hi, gd_n0, w, n0), 0.0)
    return gd(centre, gd_n0, w, n0) * (hi - lo)


@lru_cache(maxsize=16)
def _fit_lines(npts, dx, band, gd_n0, w, n0, sampling, m_avg):
    """The FIT method's lines, which depend on the arguments only (not on the seed): the DFT length,
    the bins k_lo..k_hi, their frequencies n_k (cycles/m) and amplitudes A_k (m). Cached (read-only):
    a campaign synthesises a new realisation of the same spectrum for every run."""
    n_min, n_max = band
    nfft = scipy.fft.next_fast_len(npts, real=True)
    dn = 1.0 / (nfft * dx)
    k_top = (nfft - 1) // 2  # the Nyquist bin is left empty (n_max < 1/(2dx) is enforced)
    if sampling == "integral":
        k_lo = max(1, math.ceil(n_min / dn - 0.5))
        k_hi = min(k_top, math.floor(n_max / dn + 0.5))
    else:
        k_lo = max(1, math.ceil(n_min / dn))
        k_hi = min(k_top, math.floor(n_max / dn))
    k = np.arange(k_lo, k_hi + 1)
    nk = k * dn
    if sampling == "integral":
        # Bin k stands for [n_k - dn/2, n_k + dn/2] clipped to the band: its variance is ∫ Gd dn.
        lo = np.maximum(nk - 0.5 * dn, n_min)
        hi = np.minimum(nk + 0.5 * dn, n_max)
    else:
        lo, hi = nk - 0.5 * dn, nk + 0.5 * dn
    amp = np.sqrt(2.0 * _line_power(lo, hi, nk, gd_n0, w, n0, sampling))
    if m_avg > 1:
        amp = amp * moving_average_response(nk, m_avg, dx)
    nk.setflags(write=False)
    amp.setflags(write=False)
    return nfft, k_lo, k_hi, nk, amp


@lru_cache(maxsize=16)
def _fit_coherence(npts, dx, band, gd_n0, w, n0, sampling, m_avg, distance):
    """:func:`_coherence_terms` of the lines of :func:`_fit_lines` (cached alike)."""
    return _coherence_terms(_fit_lines(npts, dx, band, gd_n0, w, n0, sampling, m_avg)[3], distance, w)


def _synth_fit(npts, dx, band, gd_n0, w, n0, sampling, tracks, model, distance, m_avg, kids):
    nfft, k_lo, k_hi, nk, amp = _fit_lines(npts, dx, band, gd_n0, w, n0, sampling, m_avg)
    terms = None
    if tracks == 2 and model == "coherent":
        terms = _fit_coherence(npts, dx, band, gd_n0, w, n0, sampling, m_avg, distance)
    coeff = _track_coefficients(amp, nk, tracks, model, distance, w, kids, terms)
    spec = np.zeros((tracks, nfft // 2 + 1), dtype=complex)
    # irfft computes (1/N)·Σ X_k e^{2πikm/N} with Hermitian symmetry: |X_k| = N·A_k/2 gives A_k cos(...)
    spec[:, k_lo : k_hi + 1] = coeff * (0.5 * nfft)
    z = scipy.fft.irfft(spec, n=nfft, axis=-1, overwrite_x=True)
    return z[:, :npts], nfft


def _synth_sine(npts, dx, band, gd_n0, w, n0, sampling, tracks, model, distance, m_avg, kids, n_waves):
    n_min, n_max = band
    edges = np.linspace(n_min, n_max, n_waves + 1)
    lo, hi = edges[:-1], edges[1:]
    # One line at a uniformly random position in each interval (shared by both tracks): no period.
    nl = lo + np.random.default_rng(kids[0]).random(n_waves) * (hi - lo)
    amp = np.sqrt(2.0 * _line_power(lo, hi, nl, gd_n0, w, n0, sampling))
    if m_avg > 1:
        amp = amp * moving_average_response(nl, m_avg, dx)
    coeff = _track_coefficients(amp, nl, tracks, model, distance, w, kids)
    # z(x_m) = Re Σ_i c_i exp(2πi n_i x_m) with m = b·no + o: exp factorises into a block part and an
    # offset part, so the sum is one complex matrix product per chunk of lines (BLAS), not a loop.
    no = max(1, int(math.ceil(math.sqrt(npts))))
    nb = int(math.ceil(npts / no))
    xo = np.arange(no) * dx
    xb = np.arange(nb) * (no * dx)
    z = np.zeros((tracks, nb, no))
    chunk = max(1, 2**22 // max(nb, no))
    for s in range(0, n_waves, chunk):
        f = nl[s : s + chunk]
        eo = np.exp(2j * np.pi * np.outer(f, xo))  # (K, no)
        eb = np.exp(2j * np.pi * np.outer(xb, f))  # (nb, K)
        for t in range(tracks):
            z[t] += ((eb * coeff[t, s : s + chunk]) @ eo).real
    return z.reshape(tracks, nb * no)[:, :npts]


def iso8608(
    road_class: str | None,
    length: float,
    dx: float,
    *,
    seed: int | np.random.SeedSequence | None = None,
    tracks: int = 2,
    method: str = "fit",
    gd_n0: float | None = None,
    waviness: float = WAVINESS,
    n0: float = N0,
    band: tuple[float, float] = BAND,
    track_model: str = "coherent",
    track_distance: float = TRACK_DISTANCE,
    contact_length: float | None = None,
    sampling: str = "integral",
    n_waves: int = 1000,
) -> Profile:
    """A random road profile with the ISO 8608 displacement PSD Gd(n) = Gd(n0)·(n/n0)^-w.

    Parameters (SI: m; spatial frequencies in cycles/m; Gd in m³):

    - ``road_class``: "A" … "H" (Gd(n0) = class geometric mean), or None with ``gd_n0`` (m³) given.
    - ``length``, ``dx``: the profile has n = round(length/dx) samples at x = 0, dx, … (m).
    - ``seed``: int, SeedSequence or None (fresh entropy, recorded in the result's ``seed``).
    - ``tracks``: 1 or 2 (left, right). ``track_model``: "coherent" (isotropic-surface coherence
      :func:`coherence` at ``track_distance`` m), "independent" or "identical".
    - ``method``: "fit" (Fourier inverse transform, the default) or "sine" (``n_waves`` random-phase
      sine waves, one at a random position in each of ``n_waves`` equal intervals of the band).
    - ``band``: (n_min, n_max); Gd is zero outside it. Needs length ≥ 1/n_min and dx < 1/(2 n_max).
    - ``sampling``: "integral" (each line carries ∫Gd dn over its interval: the variance equals the band
      integral at any length) or "point" (Gd at the line frequency times the interval, the paper's form).
    - ``contact_length``: tyre enveloping, a centred moving average over this length (m), applied
      exactly in the spectral domain; None (default) for none.

    Random numbers: the seed's SeedSequence gives three child streams (spawn keys 0, 1, 2): 0 places the
    sine lines, 1 the left-track phases, 2 the right-track phases (its independent part when coherent).
    The left track is therefore the same for every track model and for ``tracks=1``.
    """
    if road_class is None:
        if gd_n0 is None:
            raise ValueError("road_class=None: give gd_n0 (m^3) for a custom PSD, or a class A..H")
        gdv = check.positive("gd_n0", gd_n0, "m^3")
        cls = None
    else:
        if gd_n0 is not None:
            raise ValueError(f"gd_n0={gd_n0!r}: give either road_class or gd_n0 (with road_class=None)")
        cls = check_class(road_class)
        gdv = GD_N0[cls]
    length = check.positive("length", length, "m")
    dx = check.positive("dx", dx, "m")
    w = _check_waviness(waviness)
    n0 = check.positive("n0", n0, "cycles/m")
    n_min, n_max = check_band(band)
    method = check.choice("method", method, METHODS)
    track_model = check.choice("track_model", track_model, TRACK_MODELS)
    sampling = check.choice("sampling", sampling, SAMPLINGS)
    tracks = check.integer("tracks", tracks, lo=1, hi=2)
    distance = check.positive("track_distance", track_distance, "m")
    n_waves = check.integer("n_waves", n_waves, lo=1)
    if 2.0 * dx * n_max >= 1.0:
        raise ValueError(
            f"dx={dx!r} m is too coarse for the band: the Nyquist frequency 1/(2dx) = {0.5 / dx:.4g} "
            f"cycles/m must exceed n_max = {n_max:g}; need dx < {0.5 / n_max:.6g} m"
        )
    # Each sample holds a few float64 and complex128 work arrays per track (FFT, phases, envelope).
    check_fits(
        f"a profile of length {length:g} m at dx {dx:g} m",
        (length / dx) * tracks * 96.0,
        "shorten length or coarsen dx",
    )
    npts = int(round(length / dx))
    if npts * dx * n_min < 1.0 - 1e-9:
        raise ValueError(
            f"length={length!r} m is too short for the band: its lowest frequency n_min = {n_min:g} "
            f"cycles/m needs length >= 1/n_min = {1.0 / n_min:.6g} m (or raise band[0])"
        )
    m_avg = 1 if contact_length is None else moving_average_length(contact_length, dx)
    entropy, key, kids = _seed_sequences(seed)
    args = (npts, dx, (n_min, n_max), gdv, w, n0, sampling, tracks, track_model, distance, m_avg, kids)
    if method == "fit":
        z, nfft = _synth_fit(*args)
    else:
        z, nfft = _synth_sine(*args, int(n_waves)), None
    return Profile(
        x=np.arange(npts) * dx,
        z=z,
        dx=dx,
        road_class=cls,
        gd_n0=gdv,
        waviness=w,
        n0=n0,
        band=(n_min, n_max),
        method=method,
        seed=entropy,
        spawn_key=key,
        track_model=track_model if tracks == 2 else None,
        track_distance=distance if tracks == 2 else None,
        contact_length=None if contact_length is None else m_avg * dx,
        sampling=sampling,
        n_waves=int(n_waves) if method == "sine" else None,
        dft_length=nfft,
    )
