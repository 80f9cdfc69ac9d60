"""Refactorings of the core keep a pass's results: values recorded before (tests/pinned_passes.py),
on profiles made of integer arithmetic so the inputs carry the same bits on every machine.

Both roads are pinned to 1e-12 of each history's scale. On the recording machine the rigid road's
results are bit-identical, but another CPU's BLAS rounds the static equilibrium (numpy's solve) in its
last bits, and the pass carries that on: 3.1e-13 of the scale measured on an AMD EPYC (Zen) host, where
1e-13 failed; the FE road's sparse kernels also pick SIMD paths by CPU. A change of the physics or of the
step's arithmetic beyond round-off is many orders above this."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pinned_passes import ARRAYS, DATA, ROWS, cases, run

PINNED = json.loads(DATA.read_text())


@pytest.mark.parametrize("name", list(cases()))
def test_pass_results_are_pinned(name):
    result = run(name)
    want = PINNED[name]
    assert len(result.t) == want["n"]
    rtol = 1e-12
    for key in ARRAYS:
        arr = np.asarray(getattr(result, key))
        scale = want[key]["scale"]
        tol = rtol * max(scale, 1e-300)
        for r in ROWS:
            np.testing.assert_allclose(
                arr[r], want[key]["rows"][str(r)], rtol=0, atol=tol, err_msg=f"{key}[{r}]"
            )
        # The whole history, not just the rows: its energy to the same relative tolerance (x 10 for sums).
        assert np.sum(arr * arr) == pytest.approx(want[key]["sum_sq"], rel=10 * rtol, abs=1e-300), key
