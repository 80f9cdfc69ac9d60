"""ISO 2631-1:1997 §6 evaluation metrics of one (frequency-weighted) acceleration time history.

- weighted r.m.s. a_w = [ (1/T) ∫ a_w(t)² dt ]^½                     (§6.1; m/s² or rad/s²)
- running r.m.s., τ = 1 s (§6.3.1):
  linear       a_w(t0) = [ (1/τ) ∫_{t0−τ}^{t0} a_w(t)² dt ]^½            (eq. 2)
  exponential  a_w(t0) = [ (1/τ) ∫_{−∞}^{t0} a_w(t)² exp((t − t0)/τ) dt ]^½   (eq. 3)
  The signal is taken as zero before its first sample (a measurement switched on at t = 0).
- MTVV = max over t0 of the running r.m.s.                                  (eq. 4)
- VDV = [ ∫ a_w(t)⁴ dt ]^¼  in m/s^1.75 (rad/s^1.75 for rotation)          (§6.3.2, eq. 5)
- crest factor = max |a_w(t)| / a_w                                         (§6.2.1); above 9 the basic
  r.m.s. method may underestimate, and MTVV and VDV are to be reported as well (§6.3).

Integrals are sums over samples times dt = 1/fs (rectangle rule: exact for the mean of a band-limited
periodic signal sampled over whole periods).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hbr import _validate as check
from hbr.comfort._checks import check_duration, check_fs, check_signal
from hbr.comfort.frequency_weighting import apply_weighting

__all__ = [
    "CREST_FACTOR_LIMIT",
    "RUNNING_METHODS",
    "SignalMetrics",
    "crest_factor",
    "mtvv",
    "rms",
    "running_rms",
    "signal_metrics",
    "vdv",
    "weighted_rms",
]

#: ISO 2631-1 §6.2.1: the basic method suffices for crest factors up to 9.
CREST_FACTOR_LIMIT = 9.0
#: Integration of the running r.m.s. (ISO 2631-1 §6.3.1).
RUNNING_METHODS = ("linear", "exponential")


def _weighted(a: object, fs: object, name: str | None) -> tuple[np.ndarray, float]:
    fs = check_fs(fs)
    x = check_signal(a, "a", min_samples=2)
    if name is not None:
        x = apply_weighting(x, fs, name)
    return x, fs


def rms(a: object) -> float | np.ndarray:
    """Plain r.m.s. of ``a`` over its last axis (same unit as ``a``)."""
    x = check_signal(a, "a", min_samples=1)
    out = np.sqrt(np.mean(x * x, axis=-1))
    return float(out) if out.ndim == 0 else out


def weighted_rms(a: object, fs: float, name: str | None = "Wk") -> float:
    """Frequency-weighted r.m.s. a_w of acceleration ``a`` sampled at ``fs`` Hz with weighting ``name``.

    m/s² for translational, rad/s² for rotational signals. ``name=None``: un-weighted r.m.s.
    """
    x, _ = _weighted(a, fs, name)
    out = np.sqrt(np.mean(x * x, axis=-1))
    return float(out) if out.ndim == 0 else out


def vdv(a: object, fs: float, name: str | None = "Wk") -> float:
    """Vibration dose value [∫ a_w⁴ dt]^¼ in m/s^1.75 (rad/s^1.75 for rotation); ``name=None``: none."""
    x, fs = _weighted(a, fs, name)
    x2 = x * x
    out = (np.sum(x2 * x2, axis=-1) / fs) ** 0.25
    return float(out) if out.ndim == 0 else out


def _check_tau(tau: object) -> float:
    """The running r.m.s. integration time τ (s), > 0."""
    return check.number(
        "tau", tau, "s", lo=0.0, lo_open=True, what="a finite integration time > 0 s (ISO 2631-1: 1 s)"
    )


def _running_mean_square(x2: np.ndarray, fs: float, tau: float, method: str) -> np.ndarray:
    """Running mean square of the squared signal ``x2`` (1-D)."""
    if method == "linear":
        w = max(1, int(round(tau * fs)))
        c = np.cumsum(x2)
        out = c.copy()
        out[w:] -= c[:-w]
        return out / w  # divided by τ: the signal is zero before t = 0
    # Exponential: y[n] = α·y[n−1] + (1−α)·x²[n], α = exp(−dt/τ): the exact average of a signal held
    # constant over each sample interval (its weights sum to one, so a constant passes unchanged).
    from scipy.signal import lfilter  # imported here: scipy.signal costs ~1 s to import

    alpha = np.exp(-1.0 / (fs * tau))
    return lfilter([1.0 - alpha], [1.0, -alpha], x2)


def _max_running_mean_square(x2: np.ndarray, fs: float, tau: float, method: str) -> float:
    """max of :func:`_running_mean_square` without keeping the whole running array (linear case)."""
    if method != "linear":
        return float(np.max(_running_mean_square(x2, fs, tau, method)))
    w = max(1, int(round(tau * fs)))
    c = np.cumsum(x2)
    best = float(np.max(c[:w]))  # windows reaching back before t = 0 (signal zero there)
    if c.size > w:
        best = max(best, float(np.max(c[w:] - c[:-w])))
    return best / w


def running_rms(
    a: object, fs: float, name: str | None = None, tau: float = 1.0, method: str = "linear"
) -> np.ndarray:
    """Running r.m.s. a_w(t0) at every sample (ISO 2631-1 §6.3.1), τ in s, ``method`` "linear" or
    "exponential"; its maximum is :func:`mtvv`, whose arguments it takes in the same order. ``a`` is
    weighted with ``name`` first ("Wk" ...); ``name=None`` (default): ``a`` is already weighted.

    The older order ``running_rms(a_w, fs, tau, method, name)`` (a number third) still works."""
    if name is not None and not isinstance(name, str):  # the older positional order: a number third
        name, tau, method = (
            method if method not in RUNNING_METHODS else None,
            name,
            tau if isinstance(tau, str) else method,
        )
    x, fs, tau, method = _one_history(a, fs, name, tau, ("method", method), "a running r.m.s.")
    return np.sqrt(_running_mean_square(x * x, fs, tau, method))


def _one_history(
    a: object, fs: float, name: str | None, tau: object, running: tuple[str, object], purpose: str
) -> tuple[np.ndarray, float, float, str]:
    """``a`` weighted with ``name``, checked to be one time history of at least one integration time τ
    (s); ``running``: (argument name, value) of the running r.m.s. integration. (x, fs, tau, running)."""
    tau = _check_tau(tau)
    method = check.choice(running[0], running[1], RUNNING_METHODS)
    x, fs = _weighted(a, fs, name)
    if x.ndim != 1:
        raise ValueError(f"a must be one time history (1-D), got shape {x.shape}")
    check_duration(x.size, fs, tau, "a", f"(one integration time tau of signal for {purpose})")
    return x, fs, tau, method


def mtvv(a: object, fs: float, name: str | None = "Wk", tau: float = 1.0, method: str = "linear") -> float:
    """Maximum transient vibration value max_t0 a_w(t0) (ISO 2631-1 eq. 4), m/s² or rad/s²."""
    return float(np.max(running_rms(a, fs, name, tau, method)))


def crest_factor(a: object, fs: float, name: str | None = "Wk") -> float:
    """max |a_w| / a_w (dimensionless). A signal that is zero everywhere has crest factor 0 by convention."""
    x, _ = _weighted(a, fs, name)
    r = float(np.sqrt(np.mean(x * x)))
    return float(np.max(np.abs(x)) / r) if r > 0 else 0.0


@dataclass(frozen=True)
class SignalMetrics:
    """All ISO 2631-1 §6 metrics of one axis; units: a_w, MTVV, peak in the signal's unit (m/s² or
    rad/s²), VDV in that unit × s^0.25 (m/s^1.75), duration in s."""

    weighting: str | None
    a_w: float
    vdv: float
    mtvv: float
    crest_factor: float
    peak: float
    duration: float
    running: str
    tau: float

    @property
    def crest_flag(self) -> bool:
        """True when the crest factor exceeds 9: report VDV and MTVV, not a_w alone."""
        return self.crest_factor > CREST_FACTOR_LIMIT

    @property
    def mtvv_ratio(self) -> float:
        """MTVV / a_w; above 1.5 ISO 2631-1 §6.3.3 recommends the additional methods."""
        return self.mtvv / self.a_w if self.a_w > 0 else 0.0

    @property
    def vdv_ratio(self) -> float:
        """VDV / (a_w·T^¼); above 1.75 ISO 2631-1 §6.3.3 recommends the additional methods."""
        return self.vdv / (self.a_w * self.duration**0.25) if self.a_w > 0 else 0.0

    def to_dict(self) -> dict[str, object]:
        return {
            "weighting": self.weighting,
            "a_w": self.a_w,
            "vdv": self.vdv,
            "mtvv": self.mtvv,
            "crest_factor": self.crest_factor,
            "crest_flag": self.crest_flag,
            "peak": self.peak,
            "mtvv_ratio": self.mtvv_ratio,
            "vdv_ratio": self.vdv_ratio,
            "duration_s": self.duration,
            "running": self.running,
            "tau_s": self.tau,
        }


def signal_metrics(
    a: object, fs: float, name: str | None, tau: float = 1.0, running: str = "linear"
) -> SignalMetrics:
    """Weight ``a`` once (``name=None``: no weighting) and compute every metric from it."""
    x, fs, tau, running = _one_history(a, fs, name, tau, ("running", running), "MTVV")
    return _metrics_of_weighted(x, fs, name, tau, running)


#: Rows longer than this are measured one at a time in cache-sized chunks rather than stacked.
ROW_STACK_MAX = 1 << 16
_CHUNK = 1 << 16


def _chunked_sums(x: np.ndarray, w: int) -> tuple[float, float, float, float]:
    """Σx², Σx⁴, max x² and the largest sum of x² over w consecutive samples (windows reaching back before
    the first sample count zeros there) of a long 1-D row, in one pass of cache-sized chunks: the moving
    sum is the difference of the running cumulative sum, carried from chunk to chunk."""
    s2 = s4 = peak2 = best = 0.0
    tail = np.zeros(w)  # cumulative sums of the w samples before the chunk (zero before t = 0)
    total = 0.0
    for i in range(0, x.size, _CHUNK):
        x2 = x[i : i + _CHUNK] ** 2
        c = np.cumsum(x2)
        c += total
        ext = np.concatenate([tail, c])
        best = max(best, float(np.max(ext[w:] - ext[: ext.size - w])))
        s2 += float(np.sum(x2))
        s4 += float(np.einsum("i,i->", x2, x2))
        peak2 = max(peak2, float(np.max(x2)))
        tail, total = ext[ext.size - w :], float(c[-1])
    return s2, s4, peak2, best


#: Rows measured together by :func:`_row_sums`: their temporaries (three of 8 × 10⁴ samples) stay in
#: the L2 cache; 8 took 3.3 ms for 26 rows of 10⁴ samples where the whole stack at once took 4.2 ms.
_ROW_BLOCK = 8


def _row_sums(x: np.ndarray, w: int, fs: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per row of ``x`` (2-D): mean of x², VDV (Σx⁴/fs)^¼, max |x| and the largest mean of x² over w
    consecutive samples (windows reaching back before the first sample count zeros there), in blocks of
    :data:`_ROW_BLOCK` rows through buffers reused from block to block. Each row is reduced on its own
    (pairwise sums along the row, as np.mean), so a row's values do not depend on the rows stacked
    with it (:func:`hbr.comfort.evaluate_many` stacks across passes)."""
    k, n = x.shape
    out = np.empty((4, k))
    b = min(k, _ROW_BLOCK)
    x2, tmp, c = np.empty((b, n)), np.empty((b, n)), np.empty((b, n))
    for i in range(0, k, b):
        xb = x[i : i + b]
        m = xb.shape[0]
        sq, t, cs = x2[:m], tmp[:m], c[:m]
        np.multiply(xb, xb, out=sq)
        out[0, i : i + m] = np.mean(sq, axis=-1)
        np.multiply(sq, sq, out=t)
        out[1, i : i + m] = np.add.reduce(t, axis=-1)
        out[2, i : i + m] = np.max(sq, axis=-1)
        np.cumsum(sq, axis=-1, out=cs)
        best = np.max(cs[:, :w], axis=-1)  # windows reaching back before t = 0 (signal zero there)
        if n > w:
            d = t[:, : n - w]
            np.subtract(cs[:, w:], cs[:, : n - w], out=d)
            best = np.maximum(best, np.max(d, axis=-1))
        out[3, i : i + m] = best
    return out[0], (out[1] / fs) ** 0.25, np.sqrt(out[2]), out[3] / w


def _metrics_of_weighted_rows(
    x: np.ndarray, fs: float, name: str | None, tau: float, running: str
) -> list[SignalMetrics]:
    """:func:`_metrics_of_weighted` of every row of ``x`` (2-D): vectorised over the rows, or, for rows
    longer than ``ROW_STACK_MAX``, row by row in chunks (:func:`_chunked_sums`).

    The linear running mean square is the recursive moving sum (difference of the cumulative sum); the
    exponential one the first-order recursion of :func:`_running_mean_square`.
    """
    n = x.shape[-1]
    w = max(1, int(round(tau * fs)))
    if n > ROW_STACK_MAX and running == "linear":
        sums = np.array([_chunked_sums(r, w) for r in x]).reshape(-1, 4)
        ms, v, peak, best = sums[:, 0] / n, (sums[:, 1] / fs) ** 0.25, np.sqrt(sums[:, 2]), sums[:, 3] / w
    elif running == "linear":
        ms, v, peak, best = _row_sums(x, w, fs)
    else:
        x2 = x * x
        ms = np.mean(x2, axis=-1)
        v = (np.add.reduce(x2 * x2, axis=-1) / fs) ** 0.25
        peak = np.sqrt(np.max(x2, axis=-1))
        best = np.array([np.max(_running_mean_square(r, fs, tau, running)) for r in x2])
    a_w = np.sqrt(ms)
    m = np.sqrt(best)
    return [
        SignalMetrics(
            weighting=name,
            a_w=float(a_w[i]),
            vdv=float(v[i]),
            mtvv=float(m[i]),
            crest_factor=float(peak[i] / a_w[i]) if a_w[i] > 0 else 0.0,
            peak=float(peak[i]),
            duration=n / fs,
            running=running,
            tau=tau,
        )
        for i in range(x.shape[0])
    ]


def _metrics_of_weighted(
    x: np.ndarray, fs: float, name: str | None, tau: float, running: str
) -> SignalMetrics:
    x2 = x * x
    ms = float(np.mean(x2))
    a_w = float(np.sqrt(ms))
    v = float((np.einsum("i,i->", x2, x2) / fs) ** 0.25)  # not np.dot: BLAS would start its threads
    peak = float(np.sqrt(np.max(x2)))
    m = float(np.sqrt(_max_running_mean_square(x2, fs, tau, running)))
    return SignalMetrics(
        weighting=name,
        a_w=a_w,
        vdv=v,
        mtvv=m,
        crest_factor=peak / a_w if a_w > 0 else 0.0,
        peak=peak,
        duration=x.size / fs,
        running=running,
        tau=tau,
    )
