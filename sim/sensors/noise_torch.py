"""The depth noise model's steps (`sim.sensors.noise`) in torch, on whatever device the images are: the GPU path.

Same steps, same order, same config; (B, H, W) float32 tensors in and out. The numpy module stays the reference:
tests check each step here against it on CPU tensors (equal, or within float32 rounding where a filter sums in
another order). Randomness is drawn by a `torch.Generator` on the images' device, per pixel (`EdgeDraws`), so
nothing goes to the host; the numpy model draws per edge pixel from its own generator, so the two are samples of
the same model, not the same sample. `DeviceDepthNoise` holds the model's per-camera state on the device (the
Perlin field: `sim.sensors.perlin_torch`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from sim.config import DepthNoiseConfig
from sim.sensors.perlin import unit_vectors
from sim.sensors.perlin_torch import TorchPerlinField


def _pad(x: torch.Tensor, r: int) -> torch.Tensor:
    """Replicated borders of `r` pixels around each (H, W) image of a (B, H, W) batch, as (B, 1, H+2r, W+2r)."""
    return F.pad(x[:, None], (r, r, r, r), mode="replicate")


def clip_depth(depth: torch.Tensor, cfg: DepthNoiseConfig) -> torch.Tensor:
    """Step 1: > max -> max; < min, NaN or inf -> max (empty)."""
    d = depth.to(torch.float32)
    # `not >= min` holds for NaN and -inf; +inf meets the clamp
    return torch.where(d >= cfg.min_depth, d, cfg.max_depth).clamp(max=cfg.max_depth)


_SOBEL_X = ((-1.0, 0.0, 1.0), (-2.0, 0.0, 2.0), (-1.0, 0.0, 1.0))


# the filters' constant kernels, made once per device: on a GPU a kernel built per frame is a host copy per frame
@lru_cache(maxsize=None)
def _sobel(device: torch.device) -> torch.Tensor:
    kx = torch.tensor(_SOBEL_X, dtype=torch.float32, device=device)
    return torch.stack([kx, kx.T])[:, None]


@lru_cache(maxsize=None)
def _gaussian(ksize: int, sigma: float, device: torch.device) -> torch.Tensor:
    return torch.as_tensor(cv2.getGaussianKernel(ksize, sigma, cv2.CV_32F)[:, 0], device=device)


def edge_mask(depth: torch.Tensor, cfg: DepthNoiseConfig) -> torch.Tensor:
    """Pixels within `edge_width_px` of a depth-gradient magnitude above `edge_threshold` (m/px), as (B, H, W) bool."""
    g = F.conv2d(_pad(depth, 1), _sobel(depth.device))  # (B, 2, H, W): d/dx, d/dy
    edges = g.square().sum(1).sqrt() > 8.0 * cfg.edge_threshold  # Sobel of a unit ramp is 8
    r = cfg.edge_width_px
    if r > 0:  # dilation by a (2r+1)^2 square with replicated borders
        edges = F.max_pool2d(_pad(edges.to(torch.float32), r), 2 * r + 1, stride=1)[:, 0] > 0
    return edges


@dataclass(frozen=True)
class EdgeDraws:
    """Step 2's randomness for every pixel (only edge pixels use theirs): u in [0, 1) picks empty / neighbour /
    kept, (dh, dw) in [-r, r] the neighbour."""

    u: torch.Tensor
    dh: torch.Tensor
    dw: torch.Tensor

    @classmethod
    def draw(cls, shape: tuple[int, ...], cfg: DepthNoiseConfig, generator: torch.Generator) -> "EdgeDraws":
        device, r = generator.device, cfg.edge_shuffle_radius_px
        ints = dict(low=-r, high=r + 1, size=shape, generator=generator, device=device)
        return cls(torch.rand(shape, generator=generator, device=device), torch.randint(**ints),
                   torch.randint(**ints))


def edge_noise(depth: torch.Tensor, edges: torch.Tensor, cfg: DepthNoiseConfig, draws: EdgeDraws) -> torch.Tensor:
    """Step 2: each edge pixel is emptied, replaced by a neighbour within the radius (read from the image before
    this step), or kept."""
    b, h, w = depth.shape
    p_empty, p_shuffle = cfg.edge_empty_prob, cfg.edge_shuffle_prob
    empty = edges & (draws.u < p_empty)
    shuffle = edges & (draws.u >= p_empty) & (draws.u < p_empty + p_shuffle)
    rows = (torch.arange(h, device=depth.device)[:, None] + draws.dh).clamp(0, h - 1)
    cols = (torch.arange(w, device=depth.device)[None, :] + draws.dw).clamp(0, w - 1)
    neighbour = depth.reshape(b, -1).gather(1, (rows * w + cols).reshape(b, -1)).reshape(b, h, w)
    out = torch.where(shuffle, neighbour, depth)
    return out.masked_fill(empty, cfg.max_depth)


def holes(depth: torch.Tensor, field: torch.Tensor, threshold: torch.Tensor, cfg: DepthNoiseConfig) -> torch.Tensor:
    """Step 3: empty where the (B, H, W) hole field exceeds each image's threshold (B,), compared as the numpy
    model does: float32 noise against the largest float32 <= the float64 threshold (`noise._below_f32`)."""
    t64 = threshold.to(device=depth.device, dtype=torch.float64)
    t = t64.to(torch.float32)
    t = torch.where(t.to(torch.float64) > t64, torch.nextafter(t, torch.full_like(t, -torch.inf)), t)
    return depth.masked_fill(field.to(torch.float32) > t[:, None, None], cfg.max_depth)


def blind_spot(depth: torch.Tensor, cols: torch.Tensor, cfg: DepthNoiseConfig) -> torch.Tensor:
    """Step 4: the leftmost cols[i] columns of image i are empty."""
    left = torch.arange(depth.shape[2], device=depth.device)[None, :] < cols.to(depth.device)[:, None]  # (B, W)
    return depth.masked_fill(left[:, None, :], cfg.max_depth)


def gaussian_blur(depth: torch.Tensor, cfg: DepthNoiseConfig) -> torch.Tensor:
    """Step 5: OpenCV's Gaussian kernel for (blur_ksize, blur_sigma), separable, borders replicated."""
    k = _gaussian(cfg.blur_ksize, cfg.blur_sigma, depth.device)
    x = _pad(depth, cfg.blur_ksize // 2)
    x = F.conv2d(x, k[None, None, :, None])  # down the columns, then along the rows
    return F.conv2d(x, k[None, None, None, :])[:, 0]


def apply(depth: torch.Tensor, cfg: DepthNoiseConfig, generator: torch.Generator, field: torch.Tensor | None = None,
          threshold: torch.Tensor | None = None, blind_cols: torch.Tensor | None = None) -> torch.Tensor:
    """The enabled steps in order on a (B, H, W) batch; `field`/`threshold` (holes) and `blind_cols` (blind spot)
    are each image's state (`DepthNoiseModel`'s Perlin sample, hole threshold and blind-spot width)."""
    x = depth.to(torch.float32)
    x = clip_depth(x, cfg) if cfg.clip else torch.where(x.isfinite(), x, torch.full_like(x, cfg.max_depth))
    if cfg.edge_noise:
        x = edge_noise(x, edge_mask(x, cfg), cfg, EdgeDraws.draw(tuple(x.shape), cfg, generator))
    if cfg.holes:
        if field is None or threshold is None:
            raise ValueError("noise_torch.apply: holes need each image's field and threshold")
        x = holes(x, field, threshold, cfg)
    if cfg.blind_spot:
        if blind_cols is None:
            raise ValueError("noise_torch.apply: blind_spot needs each image's blind_cols")
        x = blind_spot(x, blind_cols, cfg)
    return gaussian_blur(x, cfg) if cfg.blur else x


class DeviceDepthNoise:
    """`DepthNoiseModel` on the images' device: per env and camera state (Perlin field, hole threshold, blind-spot
    width) as tensors there, the five steps above. A reset's state is drawn from the env's numpy generator in the
    numpy model's order (the same holes and blind spots for a seed on every device); per-frame draws (edge noise, new
    Perlin slices) come from `generator`, so a frame is noised without the host."""

    def __init__(self, cfg: DepthNoiseConfig, num_envs: int, num_cams: int, rng: np.random.Generator,
                 generator: torch.Generator) -> None:
        self.cfg, self.num_envs, self.num_cams, self.rng, self.generator = cfg, int(num_envs), int(num_cams), rng, \
            generator
        h, w = cfg.image_hw
        slots, dev = self.num_envs * self.num_cams, generator.device
        self.perlin = TorchPerlinField(slots, h, w, cfg.hole_cell_px, generator)
        self.hole_threshold = torch.zeros(slots, dtype=torch.float64, device=dev)
        self.blind_cols = torch.zeros(slots, dtype=torch.long, device=dev)
        # the numpy field draws every lattice once when it is made, before the model's first reset: drawn here too
        # (and overwritten), so the env's generator goes on in step with the host path
        self.perlin.reset(torch.arange(slots, device=dev),
                          torch.as_tensor(unit_vectors(rng, (slots, 2, self.perlin.lattice_size)), device=dev),
                          torch.as_tensor(rng.random(slots), device=dev))
        self.reset(np.arange(self.num_envs))

    def reset(self, env_ids: np.ndarray) -> None:
        """New hole fields, thresholds and blind-spot widths for every camera of these envs (host ids)."""
        env_ids = np.asarray(env_ids, dtype=np.int64).ravel()
        slots = (env_ids[:, None] * self.num_cams + np.arange(self.num_cams)[None, :]).ravel()
        dev, n = self.generator.device, len(slots)
        grad = unit_vectors(self.rng, (n, 2, self.perlin.lattice_size))
        phase = self.rng.random(n)
        lo, hi = self.cfg.blind_spot_cols_range
        threshold, cols = self.rng.uniform(*self.cfg.hole_threshold_range, n), self.rng.integers(lo, hi + 1, n)
        at = torch.as_tensor(slots, device=dev)
        self.perlin.reset(at, torch.as_tensor(grad, device=dev), torch.as_tensor(phase, device=dev))
        self.hole_threshold[at] = torch.as_tensor(threshold, device=dev)
        self.blind_cols[at] = torch.as_tensor(cols, device=dev)

    def apply(self, depth: torch.Tensor, slots: torch.Tensor) -> torch.Tensor:
        """Noisy (K, H, W) float32 frames of the state slots `slots` (env * num_cams + cam); advances their holes."""
        cfg = self.cfg
        field = self.perlin.sample(slots) if cfg.holes else None
        out = apply(depth, cfg, self.generator, field, self.hole_threshold[slots], self.blind_cols[slots])
        if cfg.holes:
            self.perlin.advance(slots, cfg.hole_speed)
        return out
