"""ISO 2631-1:1997 frequency weightings (Annex A; same definition in ISO 8041-1) and their exact
application to sampled signals.

Analog definition, with p = j·2πf and ωi = 2πfi, W(p) = Hh·Hl·Ht·Hs:

- Hh = p² / (p² + √2·ω1·p + ω1²)                     high-pass band limit (2nd-order Butterworth)
- Hl = ω2² / (p² + √2·ω2·p + ω2²)                    low-pass band limit (2nd-order Butterworth)
- Ht = (1 + p/ω3) / (1 + p/(Q4·ω4) + (p/ω4)²)        acceleration–velocity transition
- Hs = (ω5/ω6)²·(1 + p/(Q5·ω5) + (p/ω5)²) / (1 + p/(Q6·ω6) + (p/ω6)²)   upward step

A corner at infinity makes its factor 1. Overall gain K = 1.

Sampled signals (:func:`apply_weighting`) are weighted in the frequency domain by overlap-save block
convolution with the band-limited impulse response of W: the kernel is the inverse DFT of the exact complex
W(f) on a fine grid, kept from -``_NONCAUSAL_S`` to the time at which the slowest analog pole has decayed by
``_DECAY``. Its response matches the analog W(f) (magnitude and phase) for every f below fs/2 up to the
truncation error, measured in the tests: within 1e-6 relative over 0.1-80 Hz for all six weightings at
fs = 250, 500, 1000, 2000 Hz (docs/comfort.md has the table). The filter starts from rest (signal
zero before t = 0), as an analog weighting filter switched on at t = 0 would.

:func:`apply_weightings` computes the same convolution for records that are short next to the kernel (a
pass of 10 s against a 14 s kernel) with one forward FFT per signal, shared by all the weightings it needs:
the kernel is cut where the record cannot reach it (a causal lag beyond the record multiplies zeros), and
the product of spectra of length >= n + min(n_causal, n) - 1 wraps only into the n_pre outputs that are
dropped, so the kept outputs are the linear convolution, not an approximation of it. Long records go
through the overlap-save blocks.

The sample rate must be at least ``MIN_FS`` = 250 Hz, the usual floor for these weightings (standards.md
§1): the Nyquist frequency then lies 25 % above the 100 Hz band limit, so that 0.1-80 Hz and the band-limit
roll-off are represented. Lower rates are refused.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.fft as sfft

from hbr import _validate as check
from hbr.comfort._checks import check_fs, check_signal

__all__ = [
    "MIN_FS",
    "WEIGHTINGS",
    "WeightingParams",
    "apply_weighting",
    "apply_weightings",
    "kernel_response",
    "settling_time",
    "weighting",
    "weighting_complex",
]

INF = float("inf")

#: Lowest sample rate (Hz) accepted by :func:`apply_weighting` for every weighting.
MIN_FS = 250.0


@dataclass(frozen=True)
class WeightingParams:
    """Corner frequencies (Hz) and quality factors of one ISO 2631-1 weighting (∞: stage absent)."""

    name: str
    use: str
    f1: float
    f2: float
    f3: float
    f4: float
    q4: float
    f5: float
    q5: float
    f6: float
    q6: float


#: ISO 2631-1 Table A.2 (standards.md §1).
WEIGHTINGS: dict[str, WeightingParams] = {
    "Wk": WeightingParams(
        "Wk", "seat z, feet (vertical)", 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91
    ),
    "Wd": WeightingParams("Wd", "seat x, y; backrest y, z", 0.4, 100.0, 2.0, 2.0, 0.63, INF, 1.0, INF, 1.0),
    "Wc": WeightingParams("Wc", "backrest x", 0.4, 100.0, 8.0, 8.0, 0.63, INF, 1.0, INF, 1.0),
    "We": WeightingParams(
        "We", "rotational (roll, pitch, yaw)", 0.4, 100.0, 1.0, 1.0, 0.63, INF, 1.0, INF, 1.0
    ),
    "Wj": WeightingParams("Wj", "head, recumbent", 0.4, 100.0, INF, INF, 1.0, 3.75, 0.91, 5.32, 0.91),
    "Wf": WeightingParams("Wf", "motion sickness (z)", 0.08, 0.63, INF, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80),
}


def _params(name: object) -> WeightingParams:
    if not isinstance(name, str) or name not in WEIGHTINGS:
        raise ValueError(f"weighting must be one of {', '.join(map(repr, WEIGHTINGS))}; got {name!r}")
    return WEIGHTINGS[name]


def _frequencies(f: object) -> np.ndarray:
    arr = check.finite_array("f", f, "Hz")
    if np.any(arr < 0):
        raise ValueError("f must be frequencies >= 0 Hz; got a negative value")
    return arr


def _quad(p: np.ndarray, w: float, q: float) -> np.ndarray:
    """1 + p/(q·w) + (p/w)², equal to 1 for w = ∞."""
    if w == INF:
        return np.ones_like(p)
    return 1.0 + p / (q * w) + (p / w) ** 2


def _response(prm: WeightingParams, f: np.ndarray) -> np.ndarray:
    two_pi = 2.0 * np.pi
    p = 1j * two_pi * f
    w1, w2 = two_pi * prm.f1, two_pi * prm.f2
    hh = p**2 / (p**2 + np.sqrt(2.0) * w1 * p + w1**2)  # polynomial form: finite at f = 0
    hl = w2**2 / (p**2 + np.sqrt(2.0) * w2 * p + w2**2)
    num_t = np.ones_like(p) if prm.f3 == INF else 1.0 + p / (two_pi * prm.f3)
    ht = num_t / _quad(p, two_pi * prm.f4, prm.q4)
    if prm.f5 == INF and prm.f6 == INF:
        hs = np.ones_like(p)
    else:
        w5, w6 = two_pi * prm.f5, two_pi * prm.f6
        hs = (w5 / w6) ** 2 * _quad(p, w5, prm.q5) / _quad(p, w6, prm.q6)
    return hh * hl * ht * hs


def weighting_complex(name: str, f: object) -> np.ndarray | complex:
    """Complex frequency response W(j2πf) of weighting ``name`` at ``f`` (Hz, scalar or array), K = 1."""
    prm = _params(name)
    arr = _frequencies(f)
    out = _response(prm, arr)
    return complex(out) if out.ndim == 0 else out


def weighting(name: str, f: object, complex: bool = False) -> np.ndarray | float | complex:  # noqa: A002
    """|W(f)| of ISO 2631-1 weighting ``name`` ("Wk", "Wd", "We", "Wc", "Wj", "Wf") at ``f`` in Hz.

    ``complex=True`` returns the complex response W(j2πf) instead (phase included).
    Scalars give scalars, arrays give arrays.
    """
    w = weighting_complex(name, f)
    if complex:
        return w
    mag = np.abs(w)
    return float(mag) if np.ndim(mag) == 0 else mag


def _poles(prm: WeightingParams) -> np.ndarray:
    two_pi = 2.0 * np.pi
    poles = []
    for fc, q in ((prm.f1, 1 / np.sqrt(2.0)), (prm.f2, 1 / np.sqrt(2.0)), (prm.f4, prm.q4), (prm.f6, prm.q6)):
        if fc != INF:
            w = two_pi * fc
            poles.extend(np.roots([1.0, w / q, w**2]))
    return np.asarray(poles)


# The kernel is kept until the slowest pole has decayed by this factor ...
_DECAY = 1e-10
# ... and from this much before t = 0: the band-limited response is slightly non-causal (Im W(fs/2) ≠ 0
# makes the periodic spectrum jump at fs/2, hence 1/n tails on both sides).
_NONCAUSAL_S = 1.0
# Both truncated ends are tapered (half-Hann over the outer half of the non-causal part and the last fifth
# of the causal part, where the exact response has already decayed below ~1e-8): truncating the 1/n tails
# abruptly would leave a 6e-4 error at fs = 250 Hz; tapered, 3e-7.


def settling_time(name: str) -> float:
    """Time (s) after which the impulse response of ``name`` has decayed by 1e-10 (slowest pole)."""
    prm = _params(name)
    rate = np.min(-_poles(prm).real)
    return float(np.log(1.0 / _DECAY) / rate)


@lru_cache(maxsize=64)
def _kernel(name: str, fs: float) -> tuple[np.ndarray, int]:
    """Band-limited impulse response (per sample) and its number of non-causal samples."""
    prm = _params(name)
    n_causal = int(np.ceil(settling_time(name) * fs))
    n_pre = int(np.ceil(_NONCAUSAL_S * fs))
    m = sfft.next_fast_len(8 * (n_causal + n_pre), real=True)  # fine grid: its own wrap-around is negligible
    f = sfft.rfftfreq(m, 1.0 / fs)
    h = sfft.irfft(_response(prm, f), n=m)
    kernel = np.concatenate([h[m - n_pre :], h[:n_causal]])
    a = n_pre // 2
    kernel[:a] *= 0.5 - 0.5 * np.cos(np.pi * np.arange(a) / a)
    b = n_causal // 5
    kernel[kernel.size - b :] *= 0.5 + 0.5 * np.cos(np.pi * np.arange(1, b + 1) / b)
    kernel.setflags(write=False)
    return kernel, n_pre


def kernel_response(name: str, fs: float, f: object) -> np.ndarray:
    """Complex response at ``f`` (Hz) of the discrete filter :func:`apply_weighting` uses at ``fs``.

    This is the DTFT of its kernel (the non-causal part re-aligned), to compare with
    :func:`weighting_complex`: the difference is the filter's error.
    """
    fs = check_fs(fs)
    kernel, n_pre = _kernel(_params(name).name, fs)
    n = np.arange(kernel.size) - n_pre
    ff = np.atleast_1d(_frequencies(f))
    flat = ff.reshape(-1)
    out = np.empty(flat.size, complex)
    step = max(1, (1 << 22) // kernel.size)  # frequencies per block: ~64 MB of phase factors at most
    for i in range(0, flat.size, step):
        out[i : i + step] = np.exp((-2j * np.pi / fs) * np.outer(flat[i : i + step], n)) @ kernel
    return out.reshape(ff.shape)


def _check_rate(fs: float, prm: WeightingParams) -> None:
    if fs < MIN_FS:
        raise ValueError(
            f"fs = {fs:g} Hz is too low for weighting {prm.name}: at least {MIN_FS:g} Hz is needed "
            f"(Nyquist above the {WEIGHTINGS['Wk'].f2:g} Hz band limit with margin, so that 0.1-80 Hz is "
            "weighted exactly); resample the signal"
        )


def check_rate(fs: float, name: str) -> None:
    """Refuse a sample rate ``fs`` (Hz) too low for weighting ``name`` (what :func:`apply_weighting`
    and :func:`apply_weightings` refuse), before any work."""
    _check_rate(fs, _params(name))


def apply_weighting(a: object, fs: float, name: str, *, threads: int = 1) -> np.ndarray:
    """Frequency-weighted time history of ``a`` (samples along the last axis; m/s² or rad/s²).

    Overlap-save convolution with the exact band-limited kernel of W (see module docstring), same length
    as ``a``: the reference implementation. Refuses ``fs`` < ``MIN_FS`` (250 Hz). ``threads``: rows
    filtered in parallel (default 1).
    """
    fs = check_fs(fs)
    prm = _params(name)
    threads = check.integer("threads", threads, lo=1)
    x = check_signal(a, "a", min_samples=1)
    _check_rate(fs, prm)
    kernel, n_pre = _kernel(prm.name, fs)
    return _overlap_save(x, kernel, n_pre, threads)


@lru_cache(maxsize=64)
def _kernel_spectrum(name: str, fs: float, n: int, size: int) -> np.ndarray:
    """rfft (length ``size``) of the kernel cut to the lags a record of ``n`` samples can reach."""
    kernel, n_pre = _kernel(name, fs)
    spec = sfft.rfft(kernel[: n_pre + min(kernel.size - n_pre, n)], n=size)
    spec.setflags(write=False)
    return spec


def apply_weightings(
    a: object, fs: float, names: tuple[str, ...] | list[str], *, threads: int = 1
) -> dict[str, np.ndarray]:
    """Each weighting of ``names`` applied to ``a`` (samples along the last axis): {name: weighted array}.

    The same filter as :func:`apply_weighting` (equal to rounding, ~1e-15 relative), computed for records up
    to four kernel lengths long (~56 s at any fs for Wk, Wd, Wc, We, Wj) from one forward FFT of each row,
    shared by all the weightings, and one inverse FFT per weighting; longer records go block-wise.
    ``threads``: FFT workers (default 1).
    """
    fs = check_fs(fs)
    prms = [_params(n) for n in names]
    if not prms:
        raise ValueError("names must list at least one weighting")
    threads = check.integer("threads", threads, lo=1)
    x = check_signal(a, "a", min_samples=1)
    for prm in prms:
        _check_rate(fs, prm)
    n = x.shape[-1]
    kernels = {prm.name: _kernel(prm.name, fs) for prm in prms}
    n_pre = next(iter(kernels.values()))[1]  # the same for every weighting: _NONCAUSAL_S·fs
    if n > 4 * max(k.size for k, _ in kernels.values()):
        return {name: _overlap_save(x, k, n_pre, threads) for name, (k, n_pre) in kernels.items()}
    # Causal lags the record reaches; the circular convolution of that length may wrap only into the
    # n_pre outputs that are dropped: size >= n + reach - 1 (and >= the cut kernel).
    reach = max(min(k.size - n_pre, n) for k, _ in kernels.values())
    size = _fft_size(max(n + reach - 1, n_pre + reach))
    spec = sfft.rfft(x, n=size, axis=-1, workers=threads)
    out = {}
    for name in kernels:
        y = sfft.irfft(spec * _kernel_spectrum(name, fs, n, size), n=size, axis=-1, workers=threads)
        out[name] = np.ascontiguousarray(y[..., n_pre : n_pre + n])
    return out


def _fft_size(m: int) -> int:
    """The smallest 2^k, 3·2^k or 5·2^k >= m: with pocketfft these measured 10-20 % faster than the
    smallest 5-smooth length (next_fast_len) near 2·10^4."""
    sizes = [f << max(0, int(np.ceil(np.log2(m / f)))) for f in (1, 3, 5)]
    return min(s for s in sizes if s >= m)


def _overlap_save(x: np.ndarray, kernel: np.ndarray, n_pre: int, threads: int = 1) -> np.ndarray:
    """y[n] = Σ_k kernel[k]·x[n + n_pre − k] (x zero outside), along the last axis, block-wise.

    Rows are filtered one at a time (``threads`` > 1: in parallel, the FFTs release the GIL), in blocks of
    ~4× the kernel length and ~2^17 samples per FFT call: cache-friendly, much faster than one FFT of the
    whole signal.
    """
    shape = x.shape
    x2 = x.reshape(-1, shape[-1])
    out = np.empty_like(x2)

    def one(r: int) -> None:
        out[r] = _overlap_save_row(x2[r], kernel, n_pre)

    if threads == 1 or x2.shape[0] == 1:
        for r in range(x2.shape[0]):
            one(r)
    else:
        with ThreadPoolExecutor(max_workers=min(threads, x2.shape[0])) as pool:
            list(pool.map(one, range(x2.shape[0])))
    return out.reshape(shape)


def _overlap_save_row(x: np.ndarray, kernel: np.ndarray, n_pre: int) -> np.ndarray:
    n = x.size
    m = kernel.size
    block = 1 << int(np.ceil(np.log2(max(4 * m, 4096))))
    hop = block - m + 1
    n_blocks = -(-(n + n_pre) // hop)
    padded = np.zeros((m - 1) + n_blocks * hop + (block - hop))
    padded[m - 1 : m - 1 + n] = x
    windows = np.lib.stride_tricks.sliding_window_view(padded, block)
    kf = sfft.rfft(kernel, n=block)
    out = np.empty(n_blocks * hop)
    # ~2^17 samples per FFT call: measured ~30 % faster than 2^20 (the spectra stay in cache)
    chunk = max(1, (1 << 17) // block)
    for b0 in range(0, n_blocks, chunk):
        nb = min(chunk, n_blocks - b0)
        seg = windows[b0 * hop : (b0 + nb - 1) * hop + 1 : hop]  # (nb, block), a view
        spec = sfft.rfft(seg, axis=-1)
        spec *= kf
        y = sfft.irfft(spec, n=block, axis=-1, overwrite_x=True)
        out[b0 * hop : (b0 + nb) * hop] = y[:, m - 1 :].reshape(-1)
    return out[n_pre : n_pre + n]
