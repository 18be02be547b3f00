"""Pictures of a roll-out: MuJoCo's own renderer following one env's robot through the world.

The batch simulation keeps no `MjData` per env, so each frame copies that env's `qpos` into one scratch `MjData`
and renders it. Headless machines need an OpenGL platform: `use_headless_gl()` (run by `sim/__init__.py`) picks EGL
unless `MUJOCO_GL` is set; it must run before `mujoco` is first imported. No module-level import of mujoco here.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np


def use_headless_gl() -> None:
    if "DISPLAY" not in os.environ:
        os.environ.setdefault("MUJOCO_GL", "egl")


@dataclass(frozen=True)
class View:
    """A free camera that follows the base: `azimuth` 90 looks along +y (from the right of a robot heading +x)."""

    distance: float = 3.0
    azimuth: float = 120.0
    elevation: float = -20.0


VIEWS = {"side": View(azimuth=90.0), "behind": View(azimuth=180.0, elevation=-25.0), "three-quarter": View()}


class Recorder:
    """`frame(qpos)` -> (height, width, 3) uint8 image of the model in that configuration."""

    def __init__(self, model, width: int = 480, height: int = 360, view: View = View()):
        import mujoco

        self._mujoco = mujoco
        self.model, self.data = model, mujoco.MjData(model)
        # the offscreen buffer is the model's (640 x 480 unless the MJCF says more); visual fields, no physics
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        try:
            self.renderer = mujoco.Renderer(model, height, width)
        except Exception as err:  # no OpenGL platform: one line, not a GL traceback
            raise RuntimeError(f"cannot render ({type(err).__name__}: {err}); set MUJOCO_GL=egl or osmesa") from None
        # the model has no light but the headlight, which shades every face alike: steps and gaps vanish into one
        # grey. A sun from the side (added to each frame's scene) tells treads from risers.
        model.vis.headlight.ambient[:] = 0.3
        model.vis.headlight.diffuse[:] = 0.2
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance, self.camera.azimuth, self.camera.elevation = view.distance, view.azimuth, view.elevation

    def frame(self, qpos: np.ndarray) -> np.ndarray:
        self.data.qpos[:] = qpos
        self._mujoco.mj_forward(self.model, self.data)
        self.camera.lookat[:] = qpos[:3]
        self.renderer.update_scene(self.data, self.camera)
        scene = self.renderer.scene
        if scene.nlight < len(scene.lights):
            sun = scene.lights[scene.nlight]
            scene.nlight += 1
            sun.type = self._mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
            sun.dir[:], sun.pos[:] = (0.5, 0.3, -1.0), (0.0, 0.0, 10.0)
            sun.diffuse[:], sun.ambient[:], sun.specular[:] = 0.7, 0.0, 0.1
            sun.castshadow, sun.headlight = False, False
        return self.renderer.render().copy()

    def close(self) -> None:
        self.renderer.close()


def caption(img: np.ndarray, text: str, line: int = 0) -> np.ndarray:
    """Black text on a white halo, readable over sky and ground; `line` counts down from the top."""
    import cv2

    scale = 0.5 * min(1.0, img.shape[1] / 560)  # a long policy name still fits a small frame
    out, at = img.copy(), (6, int((20 + 18 * line) * scale / 0.5))
    cv2.putText(out, text, at, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 2, cv2.LINE_AA)
    cv2.putText(out, text, at, cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 1, cv2.LINE_AA)
    return out


def contact_sheet(frames: list[np.ndarray], columns: int = 4) -> np.ndarray:
    """Frames in rows of `columns` (the last row padded black)."""
    h, w, _ = frames[0].shape
    rows = -(-len(frames) // columns)
    sheet = np.zeros((rows * h, columns * w, 3), np.uint8)
    for k, f in enumerate(frames):
        r, c = divmod(k, columns)
        sheet[r * h:(r + 1) * h, c * w:(c + 1) * w] = f
    return sheet


def ffmpeg_exe() -> str:
    """The ffmpeg that encodes H.264: imageio-ffmpeg's bundled build (a pip dependency, with libx264), so a fresh
    machine needs nothing from apt; `IMAGEIO_FFMPEG_EXE` points it at another."""
    import imageio_ffmpeg

    return imageio_ffmpeg.get_ffmpeg_exe()


def write_video(frames: list[np.ndarray], path: str, fps: float) -> None:
    """H.264 in MP4 (yuv420p, the index up front): what browsers play (the encoders in OpenCV's wheel write MPEG-4
    part 2, which browsers do not play)."""
    import subprocess

    exe = ffmpeg_exe()
    h, w, _ = frames[0].shape
    cmd = [exe, "-v", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-r", f"{fps:g}",
           "-i", "-", "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2",  # yuv420p needs even sides
           "-c:v", "libx264", "-preset", "veryfast", "-crf", "26", "-pix_fmt", "yuv420p", "-movflags", "+faststart",
           "-f", "mp4", path]
    done = subprocess.run(cmd, input=np.ascontiguousarray(np.stack(frames), dtype=np.uint8).tobytes(),
                          capture_output=True)
    if done.returncode:
        raise RuntimeError(f"{path}: ffmpeg failed: {done.stderr.decode(errors='replace').strip().splitlines()[-1:]}")
