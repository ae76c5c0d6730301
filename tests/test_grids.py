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
