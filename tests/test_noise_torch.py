"""The torch depth noise steps (the GPU path) against the numpy model, step by step, on CPU tensors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sim.config import DepthNoiseConfig
from sim.sensors import noise as ref
from sim.sensors import noise_torch as tn

CFG = DepthNoiseConfig()


def scenes(n: int = 24, seed: int = 0) -> np.ndarray:
    """(n, 32, 48) depth images with what the steps act on: slanted floors, boxes in front (edges), far and missing
    pixels, and a few below the stereo minimum."""
    rng = np.random.default_rng(seed)
    h, w = CFG.image_hw
    rows, cols = np.mgrid[0:h, 0:w].astype(np.float64)
    out = np.empty((n, h, w), np.float32)
    for i in range(n):
        d = rng.uniform(0.3, 1.0) + rng.uniform(0.0, 0.08) * (h - rows) + rng.uniform(-0.01, 0.01) * cols
        r0, c0 = rng.integers(0, h - 8), rng.integers(0, w - 10)
        d[r0:r0 + rng.integers(4, 12), c0:c0 + rng.integers(5, 15)] = rng.uniform(0.2, 0.9)
        d += rng.normal(0.0, 0.003, d.shape)
        out[i] = d
    flat = out.reshape(-1)
    flat[rng.choice(flat.size, 40, replace=False)] = np.nan
    flat[rng.choice(flat.size, 20, replace=False)] = np.inf
    flat[rng.choice(flat.size, 20, replace=False)] = -np.inf
    flat[rng.choice(flat.size, 30, replace=False)] = 0.05
    return out


def test_clip_edges_blind_spot_and_holes_equal_numpy():
    depth = scenes()
    x = ref.clip_depth(depth, CFG)
    ours = tn.clip_depth(torch.from_numpy(depth), CFG)
    np.testing.assert_array_equal(ours.numpy(), x)
    edges = tn.edge_mask(ours, CFG).numpy()
    assert edges.any() and not edges.all()
    np.testing.assert_array_equal(edges, ref.edge_mask(x, CFG))
    np.testing.assert_array_equal(np.flatnonzero(edges), ref.clip_and_edges(depth, CFG)[1])  # the C kernel's

    cols = np.random.default_rng(1).integers(0, 6, len(x))
    np.testing.assert_array_equal(tn.blind_spot(ours, torch.from_numpy(cols), CFG).numpy(),
                                  ref.blind_spot(x, cols, CFG))

    model = ref.DepthNoiseModel(CFG, len(x), 1, np.random.default_rng(2))
    slots = np.arange(len(x))
    field, threshold = model.perlin.sample(slots), model.hole_threshold[slots]
    want = x.copy()
    np.putmask(want, field > ref._below_f32(threshold)[:, None, None], np.float32(CFG.max_depth))
    got = tn.holes(ours, torch.from_numpy(field), torch.from_numpy(threshold), CFG).numpy()
    assert (got == CFG.max_depth).sum() > (x == CFG.max_depth).sum()  # some holes
    np.testing.assert_array_equal(got, want)


def test_edge_noise_with_numpy_draws_equals_numpy():
    x = ref.clip_depth(scenes(seed=3), CFG)
    idx = np.flatnonzero(ref.edge_mask(x, CFG))
    want = ref.edge_noise(x, CFG, np.random.default_rng(4), idx)
    # the same draws, laid out per pixel: numpy draws u per edge pixel, then the offsets of the shuffled ones
    rng, r = np.random.default_rng(4), CFG.edge_shuffle_radius_px
    u = np.ones(x.size)
    u[idx] = rng.random(len(idx))
    s = idx[(u[idx] >= CFG.edge_empty_prob) & (u[idx] < CFG.edge_empty_prob + CFG.edge_shuffle_prob)]
    dh, dw = np.zeros(x.size, np.int64), np.zeros(x.size, np.int64)
    dh[s], dw[s] = rng.integers(-r, r + 1, len(s)), rng.integers(-r, r + 1, len(s))
    draws = tn.EdgeDraws(*(torch.from_numpy(a.reshape(x.shape)) for a in (u, dh, dw)))
    edges = torch.zeros(x.size, dtype=torch.bool)
    edges[torch.from_numpy(idx)] = True
    got = tn.edge_noise(torch.from_numpy(x), edges.reshape(x.shape), CFG, draws).numpy()
    assert (got != x).sum() > 0.3 * len(idx)
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("ksize, sigma", [(3, 1.0), (5, 1.5)])
def test_blur_matches_opencv_within_float32_rounding(ksize, sigma):
    cfg = DepthNoiseConfig(blur_ksize=ksize, blur_sigma=sigma)
    x = ref.clip_depth(scenes(seed=5), cfg)
    got = tn.gaussian_blur(torch.from_numpy(x), cfg).numpy()
    np.testing.assert_allclose(got, ref.gaussian_blur(x, cfg), rtol=0, atol=2e-6)


def test_the_whole_model_on_tensors_follows_the_numpy_model():
    cfg = DepthNoiseConfig(edge_noise=False)  # edge noise: other draws (tested above with the same ones)
    depth = scenes(seed=6)
    model = ref.DepthNoiseModel(cfg, len(depth), 1, np.random.default_rng(7))
    slots = np.arange(len(depth))
    field = model.perlin.sample(slots)  # what `apply` samples before it advances the field
    state = dict(field=torch.from_numpy(field), threshold=torch.from_numpy(model.hole_threshold[slots].copy()),
                 blind_cols=torch.from_numpy(model.blind_cols[slots].copy()))
    want = model.apply(depth[:, None])[:, 0]
    got = tn.apply(torch.from_numpy(depth), cfg, torch.Generator().manual_seed(0), **state)
    np.testing.assert_allclose(got.numpy(), want, rtol=0, atol=2e-6)
    assert got.min() >= cfg.min_depth - 1e-6 and got.max() <= cfg.max_depth + 1e-6

    # with edge noise: a seeded draw, the same from the same seed, within the clipped range
    full = [tn.apply(torch.from_numpy(depth), CFG, torch.Generator().manual_seed(8), **state) for _ in range(2)]
    torch.testing.assert_close(full[0], full[1], rtol=0, atol=0)
    assert not torch.equal(full[0], got) and full[0].min() >= CFG.min_depth - 1e-6
    with pytest.raises(ValueError, match="holes need"):
        tn.apply(torch.from_numpy(depth), CFG, torch.Generator())
