"""`parkour bench env`: env steps/s against bare physics of the same world (sim/bench.py), after the names are
checked, so a bad one fails before a world is built."""

from __future__ import annotations

from orchestrator.bench import BadOption, BenchError


def bench_env(num_envs: int, obs: str, steps: int, num_rows: int, backend: str, device: str) -> dict:
    """One observation set's throughput, or with `obs="both"` the student and the expert in alternating rounds."""
    from sim.backend import BackendError, resolve_backend
    from sim.bench import OBS_SETS, bench_env as run_env, bench_pair

    if obs not in (*OBS_SETS, "both"):
        raise BadOption(f"--obs must be one of {sorted(OBS_SETS) + ['both']}, got {obs!r}")
    sim = {"backend": backend, "device": device}
    try:
        resolve_backend(backend, device, say=lambda _: None)  # bad names fail before the world is built
        if obs == "both":
            return bench_pair(num_envs=num_envs, steps=steps, num_rows=num_rows, **sim)
        return run_env(num_envs=num_envs, obs=obs, steps=steps, num_rows=num_rows, **sim)
    except BackendError as e:
        raise BenchError(str(e)) from None
