"""Ray packets for the depth cameras: Embree's rtcIntersect16 through a small C kernel, built on first use.

embreex binds only single rays (`rtcIntersect1`) on a robust scene. Camera rays are coherent, and 16-ray packets on
a scene without Embree's robust mode cast the student env's rays ~1.9x faster (1.57 M rays: 52 ms against 100 ms on
two threads). The price of dropping robust mode: about one ray in a million passes through a shared
edge of two triangles and reads "no hit" (the depth noise model empties thousands of pixels per frame anyway).

The kernel (`embree_packets.c`) is compiled on first use (`sim.sensors.native`) and gets Embree's functions as
pointers from the libembree4 that embreex ships, so nothing is linked. Without a compiler (or with
`PARKOUR_RAY_PACKETS=0`) `load()` returns None and the ray caster keeps embreex's single rays.
"""

from __future__ import annotations

import ctypes
import glob
import os
import warnings
from functools import lru_cache
from pathlib import Path

import numpy as np

from sim.sensors import native

_SOURCE = Path(__file__).with_name("embree_packets.c")
_GEOMETRY_TRIANGLE, _BUFFER_INDEX, _BUFFER_VERTEX = 0, 0, 1
_FORMAT_UINT3, _FORMAT_FLOAT3 = 0x5003, 0x9003
_BUILD_QUALITY_MEDIUM = 1


@lru_cache(maxsize=None)
def load() -> "Packets | None":
    """The kernel and Embree's library, or None (warned once) when packets are off or cannot be built."""
    if os.environ.get("PARKOUR_RAY_PACKETS", "1") == "0":
        return None
    try:
        import embreex

        libs = glob.glob(str(Path(embreex.__file__).parent.parent / "embreex.libs" / "libembree4*"))
        embree = ctypes.CDLL(libs[0]) if libs else ctypes.CDLL("libembree4.so.4")
        return Packets(embree, native.build(_SOURCE))
    except Exception as e:  # noqa: BLE001 - any failure means the single-ray path, which is always correct
        warnings.warn(f"ray packets unavailable, casting single rays (embreex): {native.failure(e)}", stacklevel=2)
        return None


class Packets:
    """Embree's C API through ctypes (scene building, once) and the packet kernel (every cast)."""

    def __init__(self, embree: ctypes.CDLL, kernel: ctypes.CDLL) -> None:
        vp, i, u, sz = ctypes.c_void_p, ctypes.c_int, ctypes.c_uint, ctypes.c_size_t
        sigs = {"rtcNewDevice": (vp, [ctypes.c_char_p]), "rtcNewScene": (vp, [vp]), "rtcNewGeometry": (vp, [vp, i]),
                "rtcSetNewGeometryBuffer": (vp, [vp, i, u, i, sz, sz]), "rtcCommitGeometry": (None, [vp]),
                "rtcAttachGeometry": (u, [vp, vp]), "rtcReleaseGeometry": (None, [vp]),
                "rtcSetSceneBuildQuality": (None, [vp, i]), "rtcCommitScene": (None, [vp]),
                "rtcReleaseScene": (None, [vp]), "rtcReleaseDevice": (None, [vp])}
        for name, (res, args) in sigs.items():
            f = getattr(embree, name)
            f.restype, f.argtypes = res, args
        self.embree = embree
        self.intersect16 = ctypes.cast(embree.rtcIntersect16, ctypes.c_void_p).value
        self.cast16, self.cast16_cameras = kernel.cast16, kernel.cast16_cameras
        self.cast16.restype = self.cast16_cameras.restype = None
        self.cast16.argtypes = [vp, vp, ctypes.c_long, ctypes.c_long, vp, vp, vp]
        self.cast16_cameras.argtypes = [vp, vp, ctypes.c_long, ctypes.c_long, vp, vp, vp, vp, vp, vp]


class PacketScene:
    """One static triangle mesh (float32 vertices, already shifted by the caller) in its own Embree scene."""

    def __init__(self, packets: Packets, vertices: np.ndarray, faces: np.ndarray) -> None:
        e = packets.embree
        self.packets = packets
        self._device = e.rtcNewDevice(None)
        self._scene = e.rtcNewScene(self._device)
        e.rtcSetSceneBuildQuality(self._scene, _BUILD_QUALITY_MEDIUM)
        geom = e.rtcNewGeometry(self._device, _GEOMETRY_TRIANGLE)
        v = np.ascontiguousarray(vertices, dtype=np.float32)
        f = np.ascontiguousarray(faces, dtype=np.uint32)
        # Embree-owned buffers (padded as Embree needs), filled once: the scene does not depend on our arrays
        ctypes.memmove(e.rtcSetNewGeometryBuffer(geom, _BUFFER_VERTEX, 0, _FORMAT_FLOAT3, 12, len(v)), v.ctypes.data,
                       v.nbytes)
        ctypes.memmove(e.rtcSetNewGeometryBuffer(geom, _BUFFER_INDEX, 0, _FORMAT_UINT3, 12, len(f)), f.ctypes.data,
                       f.nbytes)
        e.rtcCommitGeometry(geom)
        e.rtcAttachGeometry(self._scene, geom)
        e.rtcReleaseGeometry(geom)
        e.rtcCommitScene(self._scene)

    def cast(self, org: np.ndarray, dirs: np.ndarray, tfar: np.ndarray, org_every: int = 1) -> None:
        """In place: `tfar` (M,) float32 bounds -> distances (inf for no hit); ray r starts at org[r // org_every].
        All arrays C-contiguous float32 (a copy would leave `tfar` unchanged); the GIL is released for the call."""
        arrays = (org, dirs, tfar)
        if not all(a.dtype == np.float32 and a.flags.c_contiguous for a in arrays) or dirs.size != 3 * tfar.size \
                or org.size < 3 * -(-tfar.size // org_every):
            raise ValueError("PacketScene.cast: needs C-contiguous float32 dirs (M, 3), tfar (M,) and one origin per "
                             "org_every rays")
        self.packets.cast16(self.packets.intersect16, self._scene, tfar.size, org_every, org.ctypes.data,
                            dirs.ctypes.data, tfar.ctypes.data)

    def cast_cameras(self, org: np.ndarray, rot: np.ndarray, dirs: np.ndarray, cam: np.ndarray, tfar: np.ndarray,
                     out: np.ndarray) -> None:
        """Camera k casts dirs[cam[k]] ((C, P, 3), base frame) rotated by rot[k] from org[k]; ray j is bounded by
        tfar[j]; distances into out (K, P), inf for no hit. The rotation happens in the kernel, so the K x P x 3
        world-frame directions are never written out."""
        k, p = out.shape
        f32 = (org, rot, dirs, tfar, out)
        if not (all(a.dtype == np.float32 and a.flags.c_contiguous for a in f32) and cam.dtype == np.int64
                and cam.flags.c_contiguous and org.shape == (k, 3) and rot.shape == (k, 3, 3) and dirs.ndim == 3
                and dirs.shape[1:] == (p, 3) and cam.shape == (k,) and tfar.shape == (p,)):
            raise ValueError("PacketScene.cast_cameras: needs C-contiguous float32 org (K, 3), rot (K, 3, 3), dirs "
                             "(C, P, 3), tfar (P,), out (K, P) and int64 cam (K,)")
        if k and (cam.min() < 0 or cam.max() >= len(dirs)):
            raise ValueError(f"PacketScene.cast_cameras: camera index outside [0, {len(dirs)})")
        self.packets.cast16_cameras(self.packets.intersect16, self._scene, k, p, org.ctypes.data, rot.ctypes.data,
                                    dirs.ctypes.data, cam.ctypes.data, tfar.ctypes.data, out.ctypes.data)

    def close(self) -> None:
        if self._scene:
            self.packets.embree.rtcReleaseScene(self._scene)
            self.packets.embree.rtcReleaseDevice(self._device)
            self._scene = self._device = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass
