"""Pictures for the report: training curves (per-terrain success, units on the axes), one episode of each policy
(an H.264 video and a contact sheet) and what a depth student saw."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stages.evaluate.trained import terrain_success

# besides the per-terrain success: a curve, its axis label (with units)
OTHER_CURVES = {"mean_step_reward": "mean reward per step", "action_std": "action std (rad)",
                "loss_behavior": "behaviour-cloning loss", "mean_row": "curriculum row (mean)",
                "steps_per_s": "env steps / s"}


SMOOTH = 10  # iterations: one iteration's success is of a few episodes per terrain, too noisy to read


def smooth(values: list[float], window: int) -> np.ndarray:
    """Trailing mean over up to `window` finite values (NaN where none yet)."""
    v = np.asarray(values, float)
    ok = np.isfinite(v)
    csum, cnt = np.cumsum(np.where(ok, v, 0.0)), np.cumsum(ok)
    lo = np.maximum(np.arange(len(v)) - window, -1)
    tot = csum - np.where(lo >= 0, csum[np.maximum(lo, 0)], 0.0)
    n = cnt - np.where(lo >= 0, cnt[np.maximum(lo, 0)], 0)
    return np.where(n > 0, tot / np.maximum(n, 1), np.nan)


def plot_curves(name: str, curves: dict[str, list[float]], png: Path) -> bool:
    """Per-terrain training success (%) against iteration, then the other curves present; False: nothing to draw."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    success = terrain_success(curves)
    others = [(k, label) for k, label in OTHER_CURVES.items() if k in curves]
    n = bool(success) + len(others)
    if not n:
        return False
    fig, axes = plt.subplots(1, n, figsize=(3.6 * n, 2.8), squeeze=False)
    axes = list(axes[0])
    if success:
        ax = axes.pop(0)
        for terrain, values in success.items():
            ax.plot(range(len(values)), [100 * v for v in smooth(values, SMOOTH)], label=terrain, lw=1.2)
        ax.set_ylabel(f"training success (%), {SMOOTH}-iteration mean", fontsize=8)
        ax.set_ylim(-3, 103)
        ax.legend(fontsize=7, loc="best")
    for ax, (key, label) in zip(axes, others):
        ax.plot(range(len(curves[key])), curves[key], lw=1.2)
        ax.set_ylabel(label, fontsize=8)
    for ax in fig.axes:
        ax.set_xlabel("iteration", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    fig.suptitle(name, fontsize=10)
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)
    return True


@dataclass
class Episode:
    """One watched episode of a policy, as files in the report's directory."""

    terrain: str
    difficulty: float
    outcome: str
    seconds: float
    video: Path | None = None  # H.264 mp4
    sheet: Path | None = None  # JPEG contact sheet
    depth: Path | None = None  # PNG: the student's depth images over the episode


def depth_strip(depth: list[tuple[float, np.ndarray]], png: Path, title: str, max_depth: float | None = None) -> None:
    """Each camera (rows) at a few times (columns) of the episode, metres in a colour map."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if max_depth is None:
        from sim.sensors.noise import DepthNoiseConfig

        max_depth = DepthNoiseConfig().max_depth
    picks = [depth[k] for k in np.unique(np.linspace(0, len(depth) - 1, min(5, len(depth))).round().astype(int))]
    cams = picks[0][1].shape[0]
    fig, axes = plt.subplots(cams, len(picks), figsize=(1.9 * len(picks), 1.5 * cams + 0.5), squeeze=False)
    for c in range(cams):
        for k, (t, img) in enumerate(picks):
            im = axes[c][k].imshow(img[c], cmap="viridis", vmin=0.0, vmax=max_depth)
            axes[c][k].set_xticks([])
            axes[c][k].set_yticks([])
            if c == 0:
                axes[c][k].set_title(f"t {t:.1f} s", fontsize=8)
        axes[c][0].set_ylabel(f"camera {c}", fontsize=8)
    fig.colorbar(im, ax=[a for row in axes for a in row], shrink=0.8, label="depth (m)")
    fig.suptitle(title, fontsize=9)
    fig.savefig(png, dpi=80)
    plt.close(fig)


def watch(policy_dir: Path, name: str, terrain: str, difficulty: float, out: Path, *, max_seconds: float = 8.0,
          size: tuple[int, int] = (320, 240), say=None) -> Episode:
    """Render one episode of the policy on `terrain` (the evaluation's env) into `out`: an H.264 video, a contact
    sheet, the depth images for a student."""
    import cv2

    from sim.render import contact_sheet, write_video
    from stages.evaluate.video import record

    rec = record(policy_dir, terrain, difficulty, name=name, num_envs=1, tiles=1, max_seconds=max_seconds,
                 size=size, say=say)
    ep = Episode(terrain, difficulty, rec.outcome, rec.seconds)
    picks = np.unique(np.linspace(0, len(rec.frames) - 1, 8).round().astype(int))
    ep.sheet = out / f"sheet_{name}.jpg"
    cv2.imwrite(str(ep.sheet), contact_sheet([rec.frames[k] for k in picks], 4)[:, :, ::-1],
                [cv2.IMWRITE_JPEG_QUALITY, 80])
    ep.video = out / f"video_{name}.mp4"
    write_video(rec.frames, str(ep.video), rec.fps)
    if rec.depth:
        ep.depth = out / f"depth_{name}.png"
        depth_strip(rec.depth, ep.depth, f"{name}: what its depth cameras saw ({terrain} @ {difficulty:g})")
    return ep
