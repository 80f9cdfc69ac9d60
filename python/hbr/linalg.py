"""Sparse Cholesky factorisation of symmetric positive definite matrices (the road's K, K + a0 M + a1 C).

The work is done by the Rust core (faer's supernodal LLᵀ) with a fill-reducing ordering: geometric
nested dissection of the mesh nodes (``ordering="nd"``, needs ``node_xyz``), faer's approximate minimum
degree (``"amd"``), or a permutation of your own. The symbolic analysis estimates nnz(L) and the memory
of the factor and refuses (``MemoryError``, with the numbers) a factor that would not fit in the
available memory, before any numeric work. Every factorisation is followed by a residual self-check on
a random right-hand side (``||A x - b|| / ||b|| <= 1e-10``, else :class:`hbr.FactorizationError`).

    >>> f = hbr.linalg.cholesky(K, node_xyz=road.nodes, dof_node=road.dof_node)
    >>> u = f.solve(F)                 # K u = F
    >>> f.refactor(K + a0 * M)         # same pattern: the symbolic analysis is reused

See docs/linalg.md for the ordering algorithm and measured fill.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from hbr import _core
from hbr.errors import FactorizationError

__all__ = ["CholeskyFactor", "Symbolic", "analyse", "cholesky", "nested_dissection"]

#: Largest accepted asymmetry max|A - Aᵀ| relative to max|A|.
SYMMETRY_RTOL = 1e-10


def nested_dissection(node_xyz: np.ndarray, dof_node: np.ndarray) -> np.ndarray:
    """Geometric nested-dissection permutation of the DOFs of a mesh (``perm[new] = old``).

    ``node_xyz`` (N, 3) node coordinates in m; ``dof_node`` (n,) node index of every DOF. Recursive
    bisection of the node cloud by planes of nodes across the direction with the most node planes;
    the separating plane is numbered after both halves; the DOFs of a node stay together.
    """
    xyz = np.ascontiguousarray(node_xyz, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise ValueError(f"node_xyz must have shape (N, 3); got shape {xyz.shape}")
    dn = np.ascontiguousarray(dof_node)
    if dn.ndim != 1 or not np.issubdtype(dn.dtype, np.integer):
        raise ValueError(f"dof_node must be a 1-D integer array; got shape {dn.shape}, dtype {dn.dtype}")
    return _core.nested_dissection(xyz, dn.astype(np.int64))


def _canonical(A: object, name: str = "A") -> sp.csc_matrix:
    """Check A (square, real, finite, symmetric) and return it as canonical float64 CSC."""
    if not sp.issparse(A):
        raise ValueError(f"{name} must be a scipy.sparse matrix; got {type(A).__name__}")
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(f"{name} must be a non-empty square matrix; got shape {A.shape}")
    if np.iscomplexobj(A.data):
        raise ValueError(f"{name} must be real; got dtype {A.dtype}")
    # A canonical float64 CSC input is used as it is (nothing below writes to it); anything else is
    # converted into a copy of its own, summed and sorted.
    canonical = sp.issparse(A) and A.format == "csc" and A.dtype == np.float64 and A.has_canonical_format
    A = sp.csc_matrix(A, dtype=np.float64, copy=not canonical)
    if not canonical:
        A.sum_duplicates()
        A.sort_indices()
    # One pass of the core over the arrays where they are: max|A|, max|A - A^T|, non-finite values.
    indptr, indices, data = _arrays(A)
    scale, asym_max, bad = _core.symmetry_report(A.shape[0], indptr, indices, data)
    if bad:
        raise ValueError(f"{name} has {bad} non-finite stored values (NaN or inf); all values must be finite")
    if asym_max > SYMMETRY_RTOL * scale:
        raise ValueError(
            f"{name} must be symmetric: max|A - A^T| = {asym_max:.3e} exceeds {SYMMETRY_RTOL:g} * max|A| "
            f"= {SYMMETRY_RTOL * scale:.3e}; pass the full symmetric matrix (both triangles)"
        )
    return A


def _arrays(A: sp.csc_matrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A's CSC arrays for the core: scipy's int32 or int64 indices as they are (the core reads both)."""

    def index(a: np.ndarray) -> np.ndarray:
        return a if a.dtype in (np.int32, np.int64) else a.astype(np.int64)

    return index(A.indptr), index(A.indices), np.ascontiguousarray(A.data, dtype=np.float64)


def _ordering(
    n: int, ordering: object, node_xyz: np.ndarray | None, dof_node: np.ndarray | None
) -> tuple[str, np.ndarray | None]:
    if isinstance(ordering, str):
        if ordering == "auto":
            ordering = "nd" if node_xyz is not None else "amd"
        if ordering in ("amd", "natural"):
            return ordering, None
        if ordering == "nd":
            if node_xyz is None:
                raise ValueError("ordering='nd' needs node_xyz (N, 3) (and dof_node); got node_xyz=None")
            xyz = np.asarray(node_xyz, dtype=np.float64)
            if dof_node is None:
                n_nodes = xyz.shape[0] if xyz.ndim == 2 else 0
                if n_nodes == 0 or n % n_nodes:
                    raise ValueError(
                        f"dof_node=None needs n = {n} to be a multiple of the {n_nodes} nodes; pass dof_node"
                    )
                dof_node = np.arange(n) // (n // n_nodes)
            dn = np.asarray(dof_node)
            if dn.shape != (n,):
                raise ValueError(f"dof_node must have shape ({n},) (one node per DOF); got {dn.shape}")
            return "nd", nested_dissection(xyz, dn)
        raise ValueError(
            f"ordering must be 'auto', 'nd', 'amd', 'natural' or a permutation; got {ordering!r}"
        )
    perm = np.asarray(ordering)
    if perm.shape != (n,) or not np.issubdtype(perm.dtype, np.integer):
        raise ValueError(
            f"ordering as a permutation must be an integer array of shape ({n},); got {perm.shape}"
        )
    if not np.array_equal(np.sort(perm), np.arange(n)):
        raise ValueError(f"ordering must be a permutation of 0..{n - 1} (perm[new] = old)")
    return "custom", perm.astype(np.int64)


class Symbolic:
    """Symbolic analysis of a sparsity pattern: ordering, structure of L and its estimates.

    ``nnz_l`` exact nonzeros of L (with diagonal); ``len_val`` values stored (supernodes keep some
    explicit zeros); ``memory_bytes`` bytes of the numeric phase (factor + workspace); ``flops``
    Σ c_j² over the column counts of L; ``perm`` the permutation used (``perm[new] = old``).
    """

    def __init__(self, core: object, ordering_s: float = 0.0):
        self._core = core
        self.ordering_s = ordering_s

    n = property(lambda self: self._core.n)
    nnz_l = property(lambda self: self._core.nnz_l)
    len_val = property(lambda self: self._core.len_val)
    flops = property(lambda self: self._core.flops)
    memory_bytes = property(lambda self: self._core.memory_bytes)
    supernodal = property(lambda self: self._core.supernodal)
    ordering = property(lambda self: self._core.ordering)
    id = property(lambda self: self._core.id)
    n_factorizations = property(lambda self: self._core.n_factorizations)
    analyse_s = property(lambda self: self._core.analyse_s)
    parallel = property(lambda self: self._core.parallel)
    perm = property(lambda self: self._core.perm)

    def __repr__(self) -> str:
        return (
            f"Symbolic(n={self.n}, ordering={self.ordering!r}, nnz_l={self.nnz_l}, "
            f"memory={self.memory_bytes / 1e9:.3f} GB)"
        )


def analyse(
    A: sp.spmatrix,
    *,
    ordering: object = "auto",
    node_xyz: np.ndarray | None = None,
    dof_node: np.ndarray | None = None,
    parallel: bool = True,
    memory_limit: int | None = None,
) -> Symbolic:
    """Symbolic analysis of the pattern of ``A`` (see :func:`cholesky` for the parameters).

    Raises ``MemoryError`` (with nnz(L), bytes needed and bytes available) when the factor would not
    fit in ``memory_limit`` bytes (default: MemAvailable of /proc/meminfo).
    """
    A = _canonical(A)
    return _analyse_canonical(A, ordering, node_xyz, dof_node, parallel, memory_limit)


def _analyse_canonical(
    A: sp.csc_matrix,
    ordering: object,
    node_xyz: np.ndarray | None,
    dof_node: np.ndarray | None,
    parallel: bool,
    memory_limit: int | None,
) -> Symbolic:
    if memory_limit is not None and (not isinstance(memory_limit, int | np.integer) or memory_limit < 0):
        raise ValueError(f"memory_limit must be a non-negative number of bytes or None; got {memory_limit!r}")
    n = A.shape[0]
    t0 = time.perf_counter()
    kind, perm = _ordering(n, ordering, node_xyz, dof_node)
    ordering_s = time.perf_counter() - t0 if kind == "nd" else 0.0
    indptr, indices, _ = _arrays(A)
    core = _core.analyse(
        indptr,
        indices,
        n,
        kind,
        perm,
        parallel=bool(parallel),
        memory_limit=None if memory_limit is None else int(memory_limit),
    )
    return Symbolic(core, ordering_s)


class CholeskyFactor:
    """A checked Cholesky factor ``P A Pᵀ = L Lᵀ``: solve, refactor with new values on the same pattern."""

    def __init__(self, core: object, symbolic: Symbolic, factor_total_s: float):
        self._core = core
        self.symbolic = symbolic
        self._factor_total_s = factor_total_s

    @property
    def n(self) -> int:
        return self.symbolic.n

    @property
    def nnz_l(self) -> int:
        """Exact nonzeros of L (lower triangle with diagonal)."""
        return self.symbolic.nnz_l

    @property
    def memory_bytes(self) -> int:
        """Bytes of the numeric phase: factor values plus workspace."""
        return self.symbolic.memory_bytes

    @property
    def residual(self) -> float:
        """Relative residual ||A x - b|| / ||b|| of the self-check after the last factorisation."""
        return self._core.residual

    @property
    def numeric_path(self) -> str:
        """Code path of the last numeric factorisation: 'faer-sequential', 'faer-parallel' (faer's
        parallel dense kernels) or 'tree-parallel' (independent subtrees on separate threads)."""
        return self._core.numeric_path

    @property
    def timings(self) -> dict[str, float]:
        """Wall times in s: ordering_s (ND), analyse_s (symbolic), factor_s (numeric), factor_total_s
        (numeric + residual check + conversions)."""
        return {
            "ordering_s": self.symbolic.ordering_s,
            "analyse_s": self.symbolic.analyse_s,
            "factor_s": self._core.factor_s,
            "factor_total_s": self._factor_total_s,
        }

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve ``A x = b`` for ``b`` of shape (n,) or (n, k); returns a new array."""
        b = np.asarray(b)
        if np.iscomplexobj(b):
            raise ValueError(f"b must be real; got dtype {b.dtype}")
        b = np.asarray(b, dtype=np.float64)
        if b.ndim not in (1, 2) or b.shape[0] != self.n:
            raise ValueError(f"b must have shape ({self.n},) or ({self.n}, k); got {b.shape}")
        if not np.all(np.isfinite(b)):
            raise ValueError("b has non-finite values (NaN or inf); all values must be finite")
        x = self._core.solve_vec(np.ascontiguousarray(b)) if b.ndim == 1 else self._core.solve_mat(b)
        if not np.all(np.isfinite(x)):  # e.g. a matrix of subnormal entries: 1/4e-309 overflows
            raise FactorizationError(
                "solve overflowed: x has NaN or inf for a finite b; A is too badly scaled (rescale A and b)"
            )
        return x

    def refactor(self, A_new: sp.spmatrix) -> None:
        """Factorise new values on the analysed pattern (e.g. K + a0 M + a1 C for a new dt), reusing
        the symbolic analysis; then the residual self-check."""
        A_new = _canonical(A_new, "A_new")
        if A_new.shape[0] != self.n:
            raise ValueError(f"A_new must have shape {(self.n, self.n)}; got {A_new.shape}")
        t0 = time.perf_counter()
        self._core.refactor(*_arrays(A_new))
        self._factor_total_s = time.perf_counter() - t0

    def __repr__(self) -> str:
        s = self.symbolic
        return (
            f"CholeskyFactor(n={s.n}, ordering={s.ordering!r}, nnz_l={s.nnz_l}, residual={self.residual:.2e})"
        )


def cholesky(
    A: sp.spmatrix,
    *,
    ordering: object = "auto",
    node_xyz: np.ndarray | None = None,
    dof_node: np.ndarray | None = None,
    parallel: bool = True,
    memory_limit: int | None = None,
    symbolic: Symbolic | None = None,
) -> CholeskyFactor:
    """Sparse Cholesky factor of the symmetric positive definite ``A`` (scipy.sparse, both triangles).

    ordering: ``"nd"`` geometric nested dissection of ``node_xyz`` (N, 3) in m with ``dof_node`` (n,)
    the node of each DOF (default: DOFs grouped by node, n/N per node); ``"amd"`` faer's AMD;
    ``"natural"``; an integer permutation (``perm[new] = old``); ``"auto"`` (default): ``"nd"`` when
    ``node_xyz`` is given, else ``"amd"``. ``parallel``: faer's rayon path (else sequential).
    ``memory_limit``: bytes available for the factor (default MemAvailable). ``symbolic``: reuse an
    existing analysis of the same pattern (ordering arguments are then ignored).

    Raises ``ValueError`` for a matrix that is not square, symmetric, real and finite,
    ``MemoryError`` when the factor would not fit, :class:`hbr.FactorizationError` when ``A`` is not
    positive definite or the residual self-check fails.
    """
    A = _canonical(A)
    if symbolic is None:
        symbolic = _analyse_canonical(A, ordering, node_xyz, dof_node, parallel, memory_limit)
    elif symbolic.n != A.shape[0]:
        raise ValueError(f"symbolic is for n = {symbolic.n}; A has shape {A.shape}")
    t0 = time.perf_counter()
    core = _core.factorize(symbolic._core, *_arrays(A))
    return CholeskyFactor(core, symbolic, time.perf_counter() - t0)
