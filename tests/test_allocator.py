"""hbr._allocator: glibc's heap thresholds raised at import, unless the environment says otherwise."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from hbr import _allocator


class FakeLibc:
    def __init__(self, answer: int = 1):
        self.calls: list[tuple[int, int]] = []
        self.answer = answer

    def mallopt(self, param: int, value: int) -> int:
        self.calls.append((param, value))
        return self.answer


def test_tune_raises_both_thresholds_unless_the_environment_decides(monkeypatch):
    monkeypatch.setattr(_allocator, "STATE", _allocator.STATE)  # this process's own state, put back after
    libc = FakeLibc()
    assert _allocator.tune(libc, {}) == "tuned" == _allocator.STATE
    assert libc.calls == [(-3, 16 << 20), (-1, 64 << 20)]  # M_MMAP_THRESHOLD, M_TRIM_THRESHOLD
    for env, state in (
        ({"HBR_MALLOC_TUNING": "0"}, "off (HBR_MALLOC_TUNING=0)"),
        ({"MALLOC_TRIM_THRESHOLD_": "65536"}, "left to the environment (MALLOC_TRIM_THRESHOLD_)"),
        ({"MALLOC_MMAP_THRESHOLD_": "1"}, "left to the environment (MALLOC_MMAP_THRESHOLD_)"),
    ):
        libc = FakeLibc()
        assert _allocator.tune(libc, env) == state
        assert libc.calls == []  # glibc's own (or the environment's) thresholds stay
    assert _allocator.tune(FakeLibc(answer=0), {}) == "refused by glibc"
    assert _allocator.tune(FakeLibc(), {"HBR_MALLOC_TUNING": "1"}) == "tuned"


# Ten rounds of three 1 MB arrays made and freed, after one round to warm up: the minor page faults of
# the ten rounds. With the thresholds raised the second round on reuses the heap's pages (no fault);
# with glibc's defaults the freed heap above twice the largest freed mapping goes back to the kernel,
# and every round faults most of its 768 pages in again.
_CHURN = textwrap.dedent(
    """
    import resource, numpy as np, hbr
    def churn():
        a = [np.ones(131072) for _ in range(3)]
        del a
    churn()
    f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(10):
        churn()
    print(hbr.build_info()["allocator"], resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
    """
)


def _faults(**env: str) -> tuple[str, int]:
    base = {k: v for k, v in os.environ.items() if k not in ("HBR_MALLOC_TUNING", *_allocator.ENV_THRESHOLDS)}
    out = subprocess.run(
        [sys.executable, "-c", _CHURN], env={**base, **env}, capture_output=True, text=True, check=True
    ).stdout.split()
    return " ".join(out[:-1]), int(out[-1])


@pytest.mark.skipif(_allocator.glibc() is None, reason="glibc's thresholds only")
def test_import_keeps_freed_arrays_for_reuse_and_the_switch_turns_it_off():
    state, faults = _faults()
    assert state == "tuned" and faults < 100
    state, faults = _faults(HBR_MALLOC_TUNING="0")
    assert state == "off (HBR_MALLOC_TUNING=0)" and faults > 2000
