"""Behaviour cloning on a recorded dataset before DAgger: record once (physics and rendering), learn many times.

The student learns from the experts' own roll-outs (a `dataset` artifact, `stages.record`) for `bc_epochs` passes,
then DAgger fixes the states it visits itself. Each batch of `bc_batch_sequences` stored sequences is put into an
rsl_rl `RolloutStorage` shaped (sequence_length, batch) and rsl_rl's `Distillation.update` runs on it unchanged:
the same loss, optimizer, truncated BPTT (`distill.gradient_length`), gradient clipping and observation
normalisation as a DAgger update, with one pass per batch. Every sequence starts from a zero memory state.
"""

from __future__ import annotations

import time

import numpy as np
import torch
from tensordict import TensorDict

from stages.base import InputArtifact, StageContext
from stages.dataset import Dataset, load_dataset, read_header
from stages.observation_settings import observation_settings, settings_mismatch
from stages.training import save_checkpoint

WHO = "distill"


def open_dataset(ctx: StageContext, env, groups: tuple[str, ...], cfg) -> tuple[InputArtifact, Dataset] | None:
    """The `dataset` input, refused unless it was recorded with the observation settings the student reads in `env`
    (`groups`: the student's groups and its reconstruction target) and in windows `distill.gradient_length` divides."""
    art = ctx.inputs.get("dataset")
    if isinstance(art, list):
        if len(art) > 1:
            raise ValueError(f"{WHO}: inputs.dataset takes one dataset artifact, got {len(art)}")
        art = art[0] if art else None
    if art is None:
        return None
    if art.kind and art.kind != "dataset":
        raise ValueError(f"{WHO}: inputs.dataset {art.ref} is an artifact of kind {art.kind!r}, not a dataset")
    if cfg.bc_epochs == 0:
        raise ValueError(f"{WHO}: inputs.dataset {art.ref} is given but bc_epochs is 0 (set bc_epochs, or drop it)")
    header = read_header(art.path, f"{WHO}: inputs.dataset {art.ref}")
    if mismatch := settings_mismatch(header.get("observation", {}), observation_settings(env, groups)):
        raise ValueError(f"{WHO}: inputs.dataset {art.ref} {mismatch}")
    length, window = header["sequence_length"], cfg.distill.gradient_length
    if length % window:
        raise ValueError(f"{WHO}: inputs.dataset {art.ref} holds sequences of {length} steps; "
                         f"distill.gradient_length {window} must divide it")
    return art, load_dataset(art.path, f"{WHO}: inputs.dataset {art.ref}")


def _storage(cache: dict, dataset: Dataset, groups: tuple[str, ...], idx: np.ndarray, device: str, num_actions: int):
    """An rsl_rl distillation storage (steps, sequences) holding the sequences `idx` (one per batch size, reused)."""
    from rsl_rl.storage import RolloutStorage

    n, length = len(idx), dataset.sequence_length
    if n not in cache:
        template = TensorDict({g: torch.zeros(n, *dataset.groups[g]["shape"]) for g in groups}, batch_size=[n])
        cache[n] = RolloutStorage("distillation", n, length, template, [num_actions], device)
    s = cache[n]
    for g in groups:
        s.observations[g].copy_(torch.from_numpy(dataset.observations(g, idx)).transpose(0, 1))
    s.privileged_actions.copy_(torch.from_numpy(dataset.arrays["actions"][idx]).transpose(0, 1))
    s.dones.copy_(torch.from_numpy(dataset.arrays["dones"][idx]).transpose(0, 1)[..., None])
    s.step = length
    return s


def dataset_loss(student, dataset: Dataset, groups: tuple[str, ...], device: str = "cpu",
                 batch: int = 256) -> tuple[float, dict[str, float]]:
    """The student's imitation loss (MSE of its mean action against the labels) over every stored step, each
    sequence from a zero memory state as behaviour cloning sees them: the mean, and the mean per terrain."""
    names = dataset.header["terrains"]
    total, count, cache = np.zeros(len(names)), np.zeros(len(names)), {}
    with torch.inference_mode():
        for idx in np.array_split(np.arange(dataset.num_sequences), max(1, -(-dataset.num_sequences // batch))):
            s = _storage(cache, dataset, groups, idx, device, dataset.arrays["actions"].shape[-1])
            terrain = dataset.arrays["terrain_id"][idx].astype(np.int64)  # (B, L)
            student.reset()
            for t in range(dataset.sequence_length):
                error = (student(s.observations[t]) - s.privileged_actions[t]).square().mean(-1).cpu().numpy()
                np.add.at(total, terrain[:, t], error)
                np.add.at(count, terrain[:, t], 1)
                student.reset(s.dones[t].view(-1))
    student.reset()
    per_terrain = {n: float(total[i] / count[i]) for i, n in enumerate(names) if count[i]}
    return float(total.sum() / max(count.sum(), 1)), per_terrain


def behaviour_clone(runner, env, dataset: Dataset, groups: tuple[str, ...], cfg, ctx: StageContext, checkpoint,
                    curves: list[dict], infos: dict) -> list[dict]:
    """`cfg.bc_epochs` passes of rsl_rl's distillation update over the dataset, one curves row (phase "bc") and one
    checkpoint each; a resumed stage goes on after the epochs its curves hold, and skips it once DAgger has begun."""
    alg = runner.alg
    done = sum(1 for r in curves if r.get("phase") == "bc")
    if (runner.current_learning_iteration or 0) > 0 or done >= cfg.bc_epochs:
        return curves
    student = getattr(alg, "_raw_student", alg.student)
    order_rng = torch.Generator().manual_seed(cfg.seed)
    saved, cache = (alg.storage, alg.num_learning_epochs), {}
    torch.set_num_threads(max(1, getattr(ctx, "num_threads", 1)))
    alg.train_mode()
    with torch.inference_mode():  # rsl_rl's update logs the action std, which only a sampling forward sets
        student(_storage(cache, dataset, groups, np.arange(1), runner.device, env.num_actions).observations[0],
                stochastic_output=True)
    student.reset()
    try:
        alg.num_learning_epochs = 1  # an epoch is one pass over every sequence
        for epoch in range(cfg.bc_epochs):
            order = torch.randperm(dataset.num_sequences, generator=order_rng).numpy()
            if epoch < done:
                continue  # the draws of the epochs already done, so a resumed run takes the same order
            start_loss = dataset_loss(student, dataset, groups, runner.device)[0] if epoch == 0 else None
            t0, losses, updates = time.perf_counter(), {}, 0
            for idx in np.array_split(order, max(1, -(-len(order) // cfg.bc_batch_sequences))):
                alg.storage = _storage(cache, dataset, groups, idx, runner.device, env.num_actions)
                alg.last_student_hidden_state = None
                batch_losses, _ = alg.update()
                updates += dataset.sequence_length // alg.gradient_length
                for k, v in batch_losses.items():
                    losses[k] = losses.get(k, 0.0) + float(v) * len(idx) / len(order)
            seconds = time.perf_counter() - t0
            row = {"phase": "bc", "iteration": epoch, "steps_per_s": len(order) * dataset.sequence_length / seconds,
                   "updates_per_s": updates / seconds, "learning_rate": float(alg.learning_rate),
                   **{f"loss_{k}": v for k, v in losses.items()}}
            if epoch == 0:  # before and after on the whole dataset: what the epochs' running losses only suggest
                row["bc_loss_start"] = start_loss
            if epoch == cfg.bc_epochs - 1:
                row["bc_loss_end"], per_terrain = dataset_loss(student, dataset, groups, runner.device)
                row.update({f"bc_loss_end_{t}": v for t, v in per_terrain.items()})
            curves.append(row)
            ctx.log_metrics({k: v for k, v in row.items() if isinstance(v, float)}, step=len(curves))
            ctx.progress(epoch + 1, cfg.bc_epochs, steps_per_s=row["steps_per_s"])
            save_checkpoint(runner, checkpoint, curves, infos, env)
    finally:
        alg.storage, alg.num_learning_epochs = saved
        alg.last_student_hidden_state = None
        student.reset()  # DAgger's memory holds one state per env, not per stored sequence
        if hasattr(student, "feature_cache"):
            student.feature_cache.clear()
    return curves
