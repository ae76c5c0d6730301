"""The shared multilinear kernel against scipy's RegularGridInterpolator, and its NaN rule."""

import numpy as np
import pytest
from scipy.interpolate import RegularGridInterpolator

from owm_panel import grids


def _lower(coord, x):
    i = np.clip(np.searchsorted(coord, x, side="right") - 1, 0, coord.size - 2)
    return i, (x - coord[i]) / (coord[i + 1] - coord[i])


@pytest.mark.parametrize("shape", [(7,), (5, 9), (4, 3, 6, 8)])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_multilinear_matches_scipy_on_uneven_grids(shape, dtype):
    rng = np.random.default_rng(len(shape))
    axes = [np.cumsum(rng.uniform(0.2, 2.0, n)) for n in shape]
    values = rng.normal(size=(*shape, 3))
    pts = np.stack([rng.uniform(a[0], a[-1], 5000) for a in axes], axis=1)
    pts[:10] = [a[-1] for a in axes]  # on the upper edge: weight 1 on the last node
    index, weight = zip(*(_lower(a, pts[:, k]) for k, a in enumerate(axes)), strict=True)
    got = grids.multilinear(values.reshape(-1, 3).astype(dtype), shape, index, weight,
                            block=777)  # several blocks, a ragged last one
    want = RegularGridInterpolator(axes, values)(pts)
    assert got.dtype == dtype
    np.testing.assert_allclose(got.T, want, rtol=0, atol=1e-12 if dtype == np.float64 else 2e-5)


def test_single_node_axis_and_nan_corners_renormalised():
    # 2 × 1 × 2 grid; the second axis has one node (step 0), one corner is land (NaN)
    grid = np.array([[[1.0, 3.0]], [[np.nan, 7.0]]]).reshape(-1, 1)
    shape = (2, 1, 2)
    index = [np.array([0, 0]), np.array([0, 0]), np.array([0, 0])]
    weight = [np.array([0.5, 1.0]), np.array([0.0, 0.0]), np.array([0.25, 0.0])]
    out = grids.multilinear(grid, shape, index, weight)[0]
    # point 0: corners 1 (weight 0.375), 3 (0.125), NaN (0.375), 7 (0.125): NaN left out
    assert out[0] == pytest.approx((0.375 * 1 + 0.125 * 3 + 0.125 * 7) / 0.625)
    # point 1 sits on the NaN corner alone: no valid corner → NaN, never a number
    assert np.isnan(out[1])
    assert grids.stencil_has_nan(grid, shape).tolist() == [True]  # one lower-corner cell


@pytest.mark.parametrize("kind", ["uniform", "uneven", "integer", "integer_uneven", "search"])
def test_axis_brackets_like_searchsorted(kind, monkeypatch):
    rng = np.random.default_rng(7)
    if kind == "uniform":
        coord = np.linspace(55.3, 55.8, 11)
    elif kind in ("uneven", "search"):
        coord = 7.0 + np.cumsum(rng.uniform(0.002, 0.05, 60))
        if kind == "search":  # a look-up table too large: the binary search
            monkeypatch.setattr(grids.Axis, "MAX_BUCKETS", 4)
    elif kind == "integer":
        coord = 1_538_352_000 * 10**9 + 3600 * 10**9 * np.arange(500, dtype=np.int64)
    else:
        coord = 1_538_352_000 * 10**9 + 10**9 * np.cumsum(rng.integers(600, 7200, 300))
    if coord.dtype.kind == "i":
        x = np.concatenate([rng.integers(coord[0], coord[-1] + 1, 20000), coord])
    else:
        x = np.concatenate([rng.uniform(coord[0], coord[-1], 20000), coord,
                            np.nextafter(coord[1:], -np.inf), np.nextafter(coord[:-1], np.inf)])
    axis = grids.Axis(coord)
    assert (axis.lut is not None) == (kind in ("uneven", "integer_uneven"))
    i, w = axis.weights(x)
    want = np.clip(np.searchsorted(coord, x, side="right") - 1, 0, coord.size - 2)
    np.testing.assert_array_equal(i, want)
    span = (coord[want + 1] - coord[want]).astype(float)
    np.testing.assert_array_equal(w, (x - coord[want]).astype(float) / span)
    assert w.min() >= 0 and w.max() <= 1


def test_split_tables_of_mixed_precision_give_the_same_values():
    rng = np.random.default_rng(3)
    shape = (6, 4, 5)
    values = rng.normal(size=(int(np.prod(shape)), 7))
    values[17, 2] = np.nan  # a land cell in one layer: renormalised there only
    index, weight = [], []
    for n in shape:
        i = rng.integers(0, n - 1, 3000)
        index.append(i)
        weight.append(rng.uniform(0, 1, 3000))
    want = grids.multilinear(values, shape, index, weight)
    tables = grids.split_columns(values[:, :5])  # 40 bytes a row → 32 + 8
    assert [t.shape[1] for t in tables] == [4, 1]
    tables.append(values[:, 5:].astype(np.float32))
    got = grids.multilinear(tables, shape, index, weight, block=1000)
    np.testing.assert_allclose(np.concatenate(got[:2]), want[:5], rtol=1e-13, equal_nan=True)
    np.testing.assert_allclose(got[2], want[5:], rtol=2e-6, atol=2e-6)
    assert got[2].dtype == np.float32
    assert np.isnan(got[0][2]).sum() == np.isnan(want[2]).sum()
    assert grids.split_widths(14, 8) == [4, 4, 4, 2]
    assert grids.split_widths(12, 4) == [8, 4]
    assert grids.split_widths(3, 8) == [2, 1]
