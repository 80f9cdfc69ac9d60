"""Run a scenario: build the road profile and the vehicle, call the core once, name the results.

``simulate(scenario)`` returns a :class:`hbr.result.Result` (named time histories, SI units, and
``comfort()``, ``summary()``, ``save()`` / ``Result.load()``). A pass is four steps, one function each, in
one module per concept: placing the vehicles on the road and profile (:mod:`.placement`: ``_place``),
their initial state (:mod:`.initial_state`), the core's pass (:mod:`.run`: ``_run_pass``, with
:func:`simulate` and :func:`simulate_queue`) and naming its outputs (:mod:`.outputs`: ``_result``).
Many runs at once: :func:`simulate_batch` (:mod:`.batch`), or only their comfort metrics:
:func:`batch_metrics`.
"""

from __future__ import annotations

from hbr.result import Result
from hbr.simulation.batch import batch_metrics, simulate_batch
from hbr.simulation.placement import build_profile
from hbr.simulation.run import simulate, simulate_queue

__all__ = ["Result", "simulate", "simulate_batch", "batch_metrics", "simulate_queue", "build_profile"]
