"""The paper's depth noise model (sim) and the matching real-image processing (deployment).

Sim: 1) clip, 2) edge noise, 3) Perlin holes, 4) blind spot, 5) Gaussian blur, each step switchable in
`DepthNoiseConfig`. Real: clip, downsample (INTER_AREA), crop, the same blur. Empty pixels read `max_depth` (2 m),
like the paper. Output range: every value is in [min_depth, max_depth] once clipping is on (blurring a picture whose
values lie in that range keeps them there), so a policy never sees a depth below 0.15 m or above 2 m.

Images are batches (B, H, W); OpenCV filters run once on the batch stacked into one tall image (see `_per_image`).
Clip and the edge mask, ~45 % of the model's time in numpy, run as one C pass where a compiler is (`depth_edges.c`,
`clip_and_edges`; `PARKOUR_NOISE_KERNEL=0` keeps numpy).
"""

from __future__ import annotations

import ctypes
import math
import os
import warnings
from functools import lru_cache
from pathlib import Path

import cv2
import numpy as np

from sim.config import DepthNoiseConfig  # noqa: F401  (an EnvConfig field; importable from here too)
from sim.sensors import native
from sim.sensors.perlin import PerlinField

_EDGES_SOURCE = Path(__file__).with_name("depth_edges.c")


# ---- stateless steps on (B, H, W) float32 batches ------------------------------------------------------------------

def _per_image(fn, images: np.ndarray, radius: int) -> np.ndarray:
    """Apply a 2-D OpenCV filter of at most `radius` pixels to each image of a (B, H, W) batch in one call.

    The images are stacked into one tall image, each padded with `radius` replicated rows above and below, so a
    filter with BORDER_REPLICATE sees exactly the borders it would see on a single image; the pad rows (the only
    ones that mix neighbouring images) are cropped away. Equal to a per-image loop, without its per-call overhead.
    """
    b, h, w = images.shape
    if b == 0:
        return images.copy()
    padded = np.pad(images, ((0, 0), (radius, radius), (0, 0)), mode="edge") if radius else images
    tall = np.ascontiguousarray(padded).reshape(b * (h + 2 * radius), w)
    return fn(tall).reshape(b, h + 2 * radius, w)[:, radius:radius + h]


def clip_depth(depth: np.ndarray, cfg: DepthNoiseConfig) -> np.ndarray:
    """Step 1: > max -> max; < min, NaN or inf -> max (empty). Returns a new float32 array."""
    d = np.array(depth, dtype=np.float32, copy=True)
    # `not >= min` is true for NaN and -inf too; +inf passes it and meets the `minimum` below
    np.putmask(d, ~(d >= cfg.min_depth), np.float32(cfg.max_depth))
    np.minimum(d, np.float32(cfg.max_depth), out=d)
    return d


def edge_mask(depth: np.ndarray, cfg: DepthNoiseConfig) -> np.ndarray:
    """Pixels within `edge_width_px` of a depth-gradient magnitude above `edge_threshold` (m/px)."""
    def grad(stack: np.ndarray) -> np.ndarray:
        gx = cv2.Sobel(stack, cv2.CV_32F, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE)
        gy = cv2.Sobel(stack, cv2.CV_32F, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE)
        np.multiply(gx, gx, out=gx)
        gx += gy * gy
        return np.sqrt(gx, out=gx)

    # Sobel of a unit ramp is 8; `> 8 t` equals `/ 8 > t` bit for bit (a power of two scales exactly)
    edges = (_per_image(grad, depth, 1) > np.float32(8.0 * cfg.edge_threshold)).view(np.uint8)
    if cfg.edge_width_px > 0:
        kernel = np.ones((2 * cfg.edge_width_px + 1,) * 2, np.uint8)
        edges = _per_image(lambda s: cv2.dilate(s, kernel, borderType=cv2.BORDER_REPLICATE), edges, cfg.edge_width_px)
    return edges.astype(bool)


@lru_cache(maxsize=None)
def edge_kernel():
    """`clip_edges` of depth_edges.c, or None (warned once) without a compiler or with PARKOUR_NOISE_KERNEL=0."""
    if os.environ.get("PARKOUR_NOISE_KERNEL", "1") == "0":
        return None
    try:
        f = native.build(_EDGES_SOURCE).clip_edges
    except Exception as e:  # noqa: BLE001 - any failure means the numpy path, which computes the same
        warnings.warn(f"depth noise kernel unavailable, using numpy: {native.failure(e)}", stacklevel=2)
        return None
    vp, lng, i, f32 = ctypes.c_void_p, ctypes.c_long, ctypes.c_int, ctypes.c_float
    f.restype, f.argtypes = lng, [vp, vp, lng, i, i, f32, f32, f32, i, vp]
    return f


def clip_and_edges(depth: np.ndarray, cfg: DepthNoiseConfig) -> tuple[np.ndarray, np.ndarray]:
    """Step 1 and the pixels step 2 acts on: (clipped float32 copy, flat indices of its edge pixels in C order)."""
    kernel = edge_kernel()
    if kernel is None:
        x = clip_depth(depth, cfg)
        return x, np.flatnonzero(edge_mask(x, cfg))
    src = np.ascontiguousarray(depth, dtype=np.float32)
    b, h, w = src.shape
    dst, idx = np.empty_like(src), np.empty(src.size, np.int64)
    n = kernel(src.ctypes.data, dst.ctypes.data, b, h, w, cfg.min_depth, cfg.max_depth, 8.0 * cfg.edge_threshold,
               cfg.edge_width_px, idx.ctypes.data)
    if n < 0:
        raise MemoryError("clip_edges: out of memory")
    return dst, idx[:n]


def edge_noise(depth: np.ndarray, cfg: DepthNoiseConfig, rng: np.random.Generator,
               idx: np.ndarray | None = None) -> np.ndarray:
    """Step 2: each edge pixel (flat indices `idx`, default `edge_mask`'s) is emptied, replaced by a random
    neighbour within the radius, or kept."""
    _, h, w = depth.shape
    if idx is None:
        idx = np.flatnonzero(edge_mask(depth, cfg))  # flat indices, in the order np.nonzero lists them
    src = np.ascontiguousarray(depth).reshape(-1)
    out = src.copy()
    u = rng.random(len(idx))
    empty = u < cfg.edge_empty_prob
    shuffle = (u >= cfg.edge_empty_prob) & (u < cfg.edge_empty_prob + cfg.edge_shuffle_prob)
    r = cfg.edge_shuffle_radius_px
    s = idx[shuffle]
    hs, ws = (s // w) % h, s % w
    hn = np.clip(hs + rng.integers(-r, r + 1, len(s)), 0, h - 1)
    wn = np.clip(ws + rng.integers(-r, r + 1, len(s)), 0, w - 1)
    out[s] = src[s + (hn - hs) * w + (wn - ws)]  # neighbours read from the image before this step
    out[idx[empty]] = cfg.max_depth
    return out.reshape(depth.shape)


def blind_spot(depth: np.ndarray, cols: np.ndarray, cfg: DepthNoiseConfig, inplace: bool = False) -> np.ndarray:
    """Step 4: the leftmost cols[i] columns of image i are empty."""
    out = depth if inplace else depth.copy()
    cols = np.asarray(cols)
    k = min(int(cols.max(initial=0)), depth.shape[2])
    if k > 0:  # only the leftmost max(cols) columns can change
        mask = np.arange(k)[None, :] < cols[:, None]  # (B, k)
        np.copyto(out[:, :, :k], np.float32(cfg.max_depth), where=mask[:, None, :])
    return out


def gaussian_blur(depth: np.ndarray, cfg: DepthNoiseConfig) -> np.ndarray:
    """Step 5 (sim and real): Gaussian blur, borders replicated so the image edge is not darkened or brightened."""
    k = (cfg.blur_ksize, cfg.blur_ksize)
    blur = _per_image(lambda s: cv2.GaussianBlur(s, k, cfg.blur_sigma, borderType=cv2.BORDER_REPLICATE), depth,
                      cfg.blur_ksize // 2)
    return np.ascontiguousarray(blur)


def process_real(frame_m: np.ndarray, cfg: DepthNoiseConfig) -> np.ndarray:
    """A RealSense depth frame (h, w) in metres (0 = no data) -> the policy's (H, W) image.

    Clip, downsample (INTER_AREA), crop, blur: the deployment side of the noise model.
    """
    frame = np.asarray(frame_m, dtype=np.float32)
    if frame.ndim != 2 or min(frame.shape) < 1:
        raise ValueError(f"process_real: expected one (h, w) depth frame in metres, got shape {frame.shape}")
    if cfg.clip:
        frame = clip_depth(frame, cfg)
    h, w = cfg.image_hw
    top, bottom, left, right = cfg.real_crop_px
    small = cv2.resize(frame, (w + left + right, h + top + bottom), interpolation=cv2.INTER_AREA)
    small = np.ascontiguousarray(small[top:top + h, left:left + w])
    return gaussian_blur(small[None], cfg)[0] if cfg.blur else small


def matched_fov_deg(cfg: DepthNoiseConfig, real_hfov_deg: float = 87.0,
                    real_vfov_deg: float = 58.0) -> tuple[float, float]:
    """The sim camera's field of view that matches the cropped real image (for symmetric crops).

    With no crop (the default) it is the real camera's own 87 x 58 deg: the sim renders the whole D435 view at
    48 x 32, the same non-square pixels the real frame has after resizing.
    """
    h, w = cfg.image_hw
    top, bottom, left, right = cfg.real_crop_px
    hf = 2 * math.degrees(math.atan(math.tan(math.radians(real_hfov_deg) / 2) * w / (w + left + right)))
    vf = 2 * math.degrees(math.atan(math.tan(math.radians(real_vfov_deg) / 2) * h / (h + top + bottom)))
    return hf, vf


def _below_f32(x: np.ndarray) -> np.ndarray:
    """The largest float32 <= x: for float32 noise n, `n > _below_f32(t)` is exactly `n > t` in float64."""
    y = x.astype(np.float32)
    return np.where(y > x, np.nextafter(y, np.float32(-np.inf)), y)


# ---- the stateful sim model -----------------------------------------------------------------------------------------

class DepthNoiseModel:
    """Per env and camera state (Perlin hole field, hole threshold, blind-spot width) plus the five steps.

    Images come either as (n, C, H, W) for envs `env_ids` (default: all, n == num_envs) with all cameras, or flat as
    (K, H, W) for the pairs (env_ids[k], cam_ids[k]) — what the stream renders when only some cameras are due.
    Each call advances the hole field of the images it noises by `hole_speed`, so holes move a little per frame.
    """

    STEPS = ("clip", "edge_noise", "holes", "blind_spot", "blur")

    def __init__(self, cfg: DepthNoiseConfig, num_envs: int, num_cams: int, rng: np.random.Generator) -> None:
        self.cfg, self.num_envs, self.num_cams, self.rng = cfg, int(num_envs), int(num_cams), rng
        h, w = cfg.image_hw
        slots = self.num_envs * self.num_cams
        self.perlin = PerlinField(slots, h, w, cfg.hole_cell_px, rng)
        self.hole_threshold = np.zeros(slots)
        self.blind_cols = np.zeros(slots, dtype=np.int64)
        self.reset(np.arange(self.num_envs))

    def reset(self, env_ids: np.ndarray | None = None) -> None:
        """New hole fields, hole thresholds and blind-spot widths for every camera of these envs."""
        env_ids = np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids, dtype=np.int64).ravel()
        slots = (env_ids[:, None] * self.num_cams + np.arange(self.num_cams)[None, :]).ravel()
        self.perlin.reset(slots)
        self.hole_threshold[slots] = self.rng.uniform(*self.cfg.hole_threshold_range, len(slots))
        lo, hi = self.cfg.blind_spot_cols_range
        self.blind_cols[slots] = self.rng.integers(lo, hi + 1, len(slots))

    def _slots(self, depth: np.ndarray, env_ids, cam_ids) -> tuple[np.ndarray, np.ndarray]:
        """Flatten the input to (K, H, W) and return it with its state slots."""
        if depth.shape[-2:] != tuple(self.cfg.image_hw):
            raise ValueError(f"DepthNoiseModel: images must be {tuple(self.cfg.image_hw)}, got {depth.shape[-2:]}")
        if depth.ndim == 4:
            if cam_ids is not None:
                raise ValueError("DepthNoiseModel: cam_ids only go with flat (K, H, W) input")
            env_ids = np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids, dtype=np.int64).ravel()
            if depth.shape[:2] != (len(env_ids), self.num_cams):
                raise ValueError(f"DepthNoiseModel: expected ({len(env_ids)}, {self.num_cams}, H, W), "
                                 f"got {depth.shape}")
            slots = (env_ids[:, None] * self.num_cams + np.arange(self.num_cams)[None, :]).ravel()
            return depth.reshape(-1, *depth.shape[2:]), slots
        if depth.ndim == 3 and env_ids is not None and cam_ids is not None:
            env_ids = np.asarray(env_ids, dtype=np.int64).ravel()
            cam_ids = np.asarray(cam_ids, dtype=np.int64).ravel()
            if not (len(env_ids) == len(cam_ids) == len(depth)):
                raise ValueError("DepthNoiseModel: flat input needs one env_id and cam_id per image")
            return depth, env_ids * self.num_cams + cam_ids
        raise ValueError(f"DepthNoiseModel: expected (n, C, H, W), or (K, H, W) with env_ids and cam_ids; "
                         f"got {depth.shape}")

    def _run(self, depth: np.ndarray, env_ids, cam_ids, record: bool) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        cfg = self.cfg
        flat, slots = self._slots(np.asarray(depth), env_ids, cam_ids)
        steps: dict[str, np.ndarray] = {}
        x = np.asarray(flat, dtype=np.float32)
        if record:
            steps["raw"] = x.copy()
        edges = None
        if cfg.clip and cfg.edge_noise:
            x, edges = clip_and_edges(x, cfg)
        elif cfg.clip:
            x = clip_depth(x, cfg)
        else:  # later steps need finite values: missing rays still read as empty
            x = np.where(np.isfinite(x), x, np.float32(cfg.max_depth)).astype(np.float32)
        if record:
            steps["clip"] = x
        if cfg.edge_noise:
            x = edge_noise(x, cfg, self.rng, edges)
            if record:
                steps["edge_noise"] = x
        if cfg.holes:
            x = x.copy() if record else x
            np.putmask(x, self.perlin.sample(slots) > _below_f32(self.hole_threshold[slots])[:, None, None],
                       np.float32(cfg.max_depth))
            self.perlin.advance(slots, cfg.hole_speed)
            if record:
                steps["holes"] = x
        if cfg.blind_spot:
            x = blind_spot(x, self.blind_cols[slots], cfg, inplace=not record)
            if record:
                steps["blind_spot"] = x
        if cfg.blur:
            x = gaussian_blur(x, cfg)
            if record:
                steps["blur"] = x
        shape = np.shape(depth)
        return x.reshape(shape), {k: v.reshape(shape) for k, v in steps.items()}

    def apply(self, depth: np.ndarray, env_ids=None, cam_ids=None) -> np.ndarray:
        """Noisy copy of `depth` (same shape, float32); advances the hole fields of these images by one frame."""
        return self._run(depth, env_ids, cam_ids, record=False)[0]

    def steps(self, depth: np.ndarray, env_ids=None, cam_ids=None) -> dict[str, np.ndarray]:
        """The image after each enabled step, in order, starting with "raw" (advances state like `apply`)."""
        return self._run(depth, env_ids, cam_ids, record=True)[1]
