"""What makes the generated C compute exactly what the Python evaluator computes.

Two facts, each checked by the tests:

1. **The order of the sums.** The Python generator forms each output of
   ``[x_{k+1}; r_k] = M [x_k; z_k]`` as ``(v * M).sum(axis=-1)`` (element-wise products,
   then a numpy reduction along the contiguous last axis), and the moving RMS as
   ``buf.sum(axis=-1)``. numpy reduces a contiguous run of ``n`` doubles with its pairwise
   summation: a plain left-to-right sum below 8 terms, eight interleaved accumulators up to 128
   terms, and halving above that (``pairwise_sum`` in numpy's ``loops_utils.h.src``), started
   from the identity 0. :func:`numpy_sum_tree` returns that order as a binary tree, and the C
   code is written with exactly those parentheses (C never reassociates a parenthesised sum
   without ``-ffast-math``). A term whose coefficient is exactly zero is dropped from the tree:
   ``a + (+-0)`` is ``a`` (up to the sign of a zero result), so the pruned sum is the same
   number. Together with products formed one by one and no fused multiply-add
   (``-ffp-contract=off``; ``FLT_EVAL_METHOD == 0``), the double-precision C residuals are
   bit-identical to :meth:`ResidualGenerator.run <tvcfdi.runtime.ResidualGenerator.run>` for
   finite inputs.

2. **The RMS without a square root.** The Python logic compares ``sqrt(ms) > t`` (``ms`` the
   mean square). IEEE ``sqrt`` is correctly rounded, hence non-decreasing in ``ms``, so the set
   of ``ms`` with ``fl(sqrt(ms)) > t`` is the set of floats above one cut-off ``X*``: the
   largest float whose rounded square root is still ``<= t`` (:func:`sqrt_cutoff`, found by
   stepping with ``nextafter`` from ``t * t``). ``ms > X*`` is then the same decision for every
   input, NaN (false in both) and infinity (true in both) included. The generated code needs
   no ``sqrt`` and no libm.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from typing import TypeAlias

import numpy as np

from tvcfdi.runtime.kernels import PAIRWISE_BLOCK, PAIRWISE_UNROLL

__all__ = ["SumTree", "numpy_sum_tree", "pairwise_blocks", "prune", "render", "sqrt_cutoff"]

#: A leaf is a term index; a node ``(left, right)`` is ``fl(left + right)``.
SumTree: TypeAlias = "int | tuple[SumTree, SumTree]"

#: numpy's unroll factor and block size of its pairwise summation (the compiled evaluator's).
_UNROLL = PAIRWISE_UNROLL
_BLOCK = PAIRWISE_BLOCK


def _pairwise(lo: int, n: int) -> SumTree:
    if n < _UNROLL:
        node: SumTree = lo
        for i in range(lo + 1, lo + n):
            node = (node, i)
        return node
    if n <= _BLOCK:
        acc: list[SumTree] = [lo + j for j in range(_UNROLL)]
        i = _UNROLL
        while i < n - n % _UNROLL:
            acc = [(acc[j], lo + i + j) for j in range(_UNROLL)]
            i += _UNROLL
        node = (((acc[0], acc[1]), (acc[2], acc[3])), ((acc[4], acc[5]), (acc[6], acc[7])))
        while i < n:
            node = (node, lo + i)
            i += 1
        return node
    half = n // 2
    half -= half % _UNROLL
    return (_pairwise(lo, half), _pairwise(lo + half, n - half))


def numpy_sum_tree(n: int) -> SumTree | None:
    """The order in which numpy adds ``n`` contiguous doubles (``a.sum(axis=-1)``).

    The leading ``0 +`` of the reduction's identity is left out (``0 + a == a``). ``None``
    for ``n == 0``.

    Examples
    --------
    >>> numpy_sum_tree(3)
    ((0, 1), 2)
    >>> numpy_sum_tree(9)
    ((((0, 1), (2, 3)), ((4, 5), (6, 7))), 8)
    """
    return None if n <= 0 else _pairwise(0, n)


def pairwise_blocks(n: int) -> SumTree | tuple[int, int]:
    """numpy's halving above 128 terms, with each block of at most 128 left as ``(start, len)``.

    The C code sums each block with one loop that reproduces numpy's eight accumulators, and
    combines the blocks with the parentheses of this tree: no recursion at run time.

    Examples
    --------
    >>> pairwise_blocks(100)
    (0, 100)
    >>> pairwise_blocks(300)
    (((0, 72), (72, 72)), ((144, 72), (216, 84)))
    """
    def blocks(lo: int, m: int) -> object:
        if m <= _BLOCK:
            return (lo, m)
        half = m // 2
        half -= half % _UNROLL
        return ((blocks(lo, half)), blocks(lo + half, m - half))

    if n < 1:
        raise ValueError("a sum needs at least one term")
    return blocks(0, n)  # type: ignore[return-value]


def prune(tree: SumTree | None, keep: Collection[int]) -> SumTree | None:
    """The tree without the leaves not in ``keep`` (terms that are exactly zero).

    Examples
    --------
    >>> prune(((0, 1), 2), keep={0, 2})
    (0, 2)
    >>> prune(((0, 1), 2), keep=set()) is None
    True
    """
    if tree is None:
        return None
    if isinstance(tree, int):
        return tree if tree in keep else None
    left, right = prune(tree[0], keep), prune(tree[1], keep)
    if left is None:
        return right
    if right is None:
        return left
    return (left, right)


def render(tree: SumTree, term: Callable[[int], str]) -> str:
    """C text of a sum tree: ``term(i)`` for each leaf, every addition parenthesised.

    Examples
    --------
    >>> render(((0, 1), 2), lambda i: f"t{i}")
    '(t0 + t1) + t2'
    """
    def text(node: SumTree, top: bool) -> str:
        if isinstance(node, int):
            return term(node)
        body = f"{text(node[0], False)} + {text(node[1], False)}"
        return body if top else f"({body})"

    return text(tree, True)


def sqrt_cutoff(threshold: float, dtype: type = np.float64) -> np.floating:
    """The largest float ``X*`` with ``fl(sqrt(X*)) <= threshold``, in ``dtype``.

    For every float ``m`` (NaN and infinity included), ``sqrt(m) > threshold`` exactly when
    ``m > X*`` (module docstring). ``threshold`` is first rounded to ``dtype``.

    Examples
    --------
    >>> x = sqrt_cutoff(0.1)
    >>> bool(np.sqrt(x) <= 0.1 < np.sqrt(np.nextafter(x, np.inf)))
    True
    """
    with np.errstate(over="ignore", under="ignore"):
        t = dtype(threshold)
    if not (np.isfinite(t) and t > 0):
        raise ValueError(f"a threshold must be positive and finite in {np.dtype(dtype).name}, "
                         f"not {threshold!r}")
    big = np.finfo(dtype).max
    with np.errstate(over="ignore", under="ignore"):
        x = t * t
    x = dtype(big) if not np.isfinite(x) else dtype(x)
    inf = dtype(np.inf)
    with np.errstate(over="ignore"):
        return _walk(x, t, big, inf, dtype)


def _walk(x: np.floating, t: np.floating, big: np.floating, inf: np.floating,
          dtype: type) -> np.floating:
    while x > 0 and np.sqrt(x) > t:
        x = np.nextafter(x, dtype(0))
    while x < big:
        up = np.nextafter(x, inf)
        if np.sqrt(up) > t:
            break
        x = up
    return x
