"""Multilinear interpolation on rectilinear grids, many points at once.

One kernel serves the metocean sampler (time × latitude × longitude, float64, land as NaN) and
the cached response engine (depth × speed × heading × Tp, float32 tables): a C-ordered grid is
viewed as (cells, quantities), each point's 2ᵈ corner rows are gathered with one
:meth:`numpy.ndarray.take` and contracted with the products of the per-axis weights, block by
block so that the temporaries stay in cache.

Callers give, per axis, the lower bracketing index ``i`` with ``i + 1`` a valid node (clamp to
``n − 2`` with weight 1 at the upper end; a periodic axis is padded by its first node repeated
after the last) and the weight ``w`` of node ``i + 1``.
"""

from __future__ import annotations

import numpy as np

#: Points per block: the (block × 2ᵈ × quantities) gather stays within a few MB.
BLOCK = 1 << 13


def _steps(shape) -> tuple[list[int], list[int]]:
    """Row strides of a C-ordered grid and the step to the upper node (0 on a one-node axis)."""
    strides = [int(np.prod(shape[a + 1 :], dtype=np.int64)) for a in range(len(shape))]
    return strides, [s if shape[a] > 1 else 0 for a, s in enumerate(strides)]


def corner_offsets(shape) -> np.ndarray:
    """Row offsets of the 2ᵈ corners from the lower corner, corner c = Σ bitₐ·2^(d−1−a)."""
    _, step = _steps(shape)
    return np.array([sum(s for s, bit in zip(step, bits, strict=True) if bit)
                     for bits in np.ndindex(*([2] * len(shape)))], dtype=np.intp)  # fmt: skip


def stencil_has_nan(stack: np.ndarray, shape) -> np.ndarray:
    """Per lower-corner cell: does its 2ᵈ interpolation stencil hold a NaN somewhere?

    Parameters
    ----------
    stack : numpy.ndarray, shape (n_cells, n_quantities)
        The grid, C-ordered over ``shape``.
    shape : sequence of int
        Nodes per axis.

    Returns
    -------
    numpy.ndarray of bool, shape (n_cells − reach,)
        With reach the offset of the far corner.
    """
    bad = np.isnan(stack).any(axis=1)
    offsets = corner_offsets(shape)
    n_base = stack.shape[0] - int(offsets[-1])
    out = bad[:n_base].copy()
    for offset in set(offsets.tolist()) - {0}:
        out |= bad[offset : offset + n_base]
    return out


def multilinear(stack: np.ndarray, shape, index, weight, *, stencil_bad=None,
                block: int = BLOCK) -> np.ndarray:  # fmt: skip
    """Interpolate every quantity of a gridded ``stack`` at many points.

    Parameters
    ----------
    stack : numpy.ndarray, shape (n_cells, n_quantities)
        The grid, C-ordered over ``shape`` (float32 or float64; the result has its dtype).
    shape : sequence of int
        Nodes per axis.
    index : sequence of numpy.ndarray of int, each shape (n_points,)
        Lower bracketing node per axis (``index + 1`` must be a node of that axis).
    weight : sequence of numpy.ndarray of float, each shape (n_points,)
        Weight of the upper node per axis, in [0, 1].
    stencil_bad : numpy.ndarray of bool, optional
        :func:`stencil_has_nan` of the stack (computed if omitted). ``False`` declares a grid
        without NaN and skips the check.
    block : int
        Points per block.

    Returns
    -------
    numpy.ndarray, shape (n_quantities, n_points)
        Quantity-major, so that each quantity is a contiguous row.

    Notes
    -----
    .. math:: x(p) = \\frac{\\sum_c w_c(p)\\, x_c}{\\sum_{c\\,:\\,x_c \\ne \\mathrm{NaN}} w_c(p)}

    with :math:`w_c = \\prod_a w_a^{b_{c,a}} (1 - w_a)^{1 - b_{c,a}}` over the 2ᵈ corners;
    corners holding NaN are left out and the others renormalised (only for points whose
    stencil holds a NaN); a point without any valid corner is NaN.
    """
    n_axes = len(shape)
    n_q = stack.shape[1]
    strides, _ = _steps(shape)
    offsets = corner_offsets(shape)
    if stencil_bad is None:
        stencil_bad = stencil_has_nan(stack, shape)
    any_bad = stencil_bad is not False and bool(np.any(stencil_bad))
    n_points = index[0].size
    dtype = stack.dtype
    out = np.empty((n_q, n_points), dtype=dtype)
    part = np.empty((min(block, n_points), n_q), dtype=dtype)
    for start in range(0, n_points, block):
        sl = slice(start, min(start + block, n_points))
        base = index[0][sl] * strides[0]
        for a in range(1, n_axes):
            base = base + index[a][sl] * strides[a]
        w = np.ones((base.size, 1), dtype=dtype)
        for a in range(n_axes):
            wa = weight[a][sl].astype(dtype, copy=False)[:, None]
            w = np.stack([w * (1 - wa), w * wa], axis=2).reshape(base.size, -1)
        values = stack.take(base[:, None] + offsets, axis=0)  # (points, corners, quantities)
        here = part[: base.size]
        np.einsum("pc,pck->pk", w, values, out=here)
        rough = np.flatnonzero(stencil_bad[base]) if any_bad else ()
        if len(rough):
            v = values[rough]
            valid = ~np.isnan(v)
            num = np.einsum("pc,pck->pk", w[rough], np.where(valid, v, 0))
            den = np.einsum("pc,pck->pk", w[rough], valid.astype(dtype))
            with np.errstate(invalid="ignore", divide="ignore"):
                here[rough] = np.where(den > 0, num / den, np.nan)
        out[:, sl] = here.T  # the block is in cache: a cheap transpose
    return out
