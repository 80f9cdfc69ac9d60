"""Passenger comfort (``hbr.comfort``): ISO 2631-1:1997 frequency weightings and metrics, the paper's
k-weighted method, Annex C reactions, the paper's annoyance rate, and (beyond the paper) Annex B health
guidance and Annex D motion sickness. SI units: m/s² (translation), rad/s² (rotation), Hz, s.

Modules: ``frequency_weighting`` (W(f), exact weighting of sampled signals), ``metrics`` (a_w, running
r.m.s., MTVV, VDV, crest factor), ``methods`` (factor sets, total value, the "paper" and "iso2631"
methods), ``annex_c`` (reactions), ``annoyance`` (annoyance rate, δ inference, lognormal fit),
``health`` (Annex B, Annex D), ``report`` (:func:`evaluate`; many at once: :func:`evaluate_many`),
``jobs`` (weighting and measuring an evaluation's signals: the reference and the fast path),
``passenger_rows`` (one flat row of scalars per passenger: :func:`passenger_metrics`,
:func:`metric_rows`, :func:`metric_rows_many`). See docs/comfort.md.
"""

from __future__ import annotations

from hbr.comfort.annex_c import ANNEX_C, REACTION_LABELS, reactions
from hbr.comfort.annoyance import (
    DELTA,
    PAPER_ANNOYANCE_PAIRS,
    DeltaInference,
    LognormalFit,
    annoyance_membership,
    annoyance_rate,
    infer_delta,
    lognormal_fit,
)
from hbr.comfort.frequency_weighting import (
    MIN_FS,
    WEIGHTINGS,
    apply_weighting,
    apply_weightings,
    kernel_response,
    settling_time,
    weighting,
    weighting_complex,
)
from hbr.comfort.health import (
    HGCZ_A8,
    HGCZ_VDV,
    HealthAssessment,
    MotionSickness,
    a8,
    health_assessment,
    motion_sickness,
    msdv,
)
from hbr.comfort.methods import AXES, FACTOR_SETS, METHODS, Method, get_method, total_value
from hbr.comfort.metrics import (
    CREST_FACTOR_LIMIT,
    SignalMetrics,
    crest_factor,
    mtvv,
    rms,
    running_rms,
    signal_metrics,
    vdv,
    weighted_rms,
)
from hbr.comfort.passenger_rows import metric_rows, metric_rows_many, passenger_metrics
from hbr.comfort.report import ComfortReport, MethodResult, PassengerReport, evaluate, evaluate_many

__all__ = [
    "ANNEX_C",
    "AXES",
    "CREST_FACTOR_LIMIT",
    "DELTA",
    "FACTOR_SETS",
    "HGCZ_A8",
    "HGCZ_VDV",
    "METHODS",
    "MIN_FS",
    "PAPER_ANNOYANCE_PAIRS",
    "REACTION_LABELS",
    "WEIGHTINGS",
    "ComfortReport",
    "DeltaInference",
    "HealthAssessment",
    "LognormalFit",
    "Method",
    "MethodResult",
    "MotionSickness",
    "PassengerReport",
    "SignalMetrics",
    "a8",
    "annoyance_membership",
    "annoyance_rate",
    "apply_weighting",
    "apply_weightings",
    "crest_factor",
    "evaluate",
    "evaluate_many",
    "get_method",
    "health_assessment",
    "infer_delta",
    "kernel_response",
    "lognormal_fit",
    "metric_rows",
    "metric_rows_many",
    "motion_sickness",
    "msdv",
    "mtvv",
    "passenger_metrics",
    "reactions",
    "rms",
    "running_rms",
    "settling_time",
    "signal_metrics",
    "total_value",
    "vdv",
    "weighted_rms",
    "weighting",
    "weighting_complex",
]
