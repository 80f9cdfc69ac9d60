"""hbr._memory: the core's one MemAvailable reader and one refusal message, asked from Python."""

from __future__ import annotations

import sys

import pytest

from hbr import _memory


def _meminfo_available() -> int | None:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="MemAvailable is Linux's")
def test_available_bytes_is_memavailable():
    # Read twice around the core's read: MemAvailable moves with the other jobs on the machine.
    before = _meminfo_available()
    got = _memory.available_bytes()
    after = _meminfo_available()
    assert before is not None and got is not None
    assert 0.5 * min(before, after) <= got <= 2.0 * max(before, after)


def test_check_fits_names_the_sizes_the_budget_and_the_remedy():
    _memory.check_fits("a small array", 999, "nothing", limit=1000)
    with pytest.raises(MemoryError) as err:
        _memory.check_fits("a profile of length 1e+06 m", 2.5e9, "shorten length", limit=1000)
    msg = str(err.value)
    assert msg.startswith("out of memory: a profile of length 1e+06 m would need 2.500 GB (2500000000 bytes)")
    assert "(1000 bytes) are available (the memory limit given)" in msg
    assert msg.endswith("; shorten length")


@pytest.mark.parametrize("need", [1e300, float("inf"), float("nan")])
def test_sizes_beyond_any_machine_are_refused(need):
    with pytest.raises(MemoryError, match="would need"):
        _memory.check_fits("x", need, "r", limit=10**12)
