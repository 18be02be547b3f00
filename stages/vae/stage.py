"""The VAE baseline: embed the experts' motions in a latent space, freeze the decoder, train a policy through it.

Phase 1 (`vae.pt` in the work directory): the experts act on their own terrains (each env its terrain's expert,
with Gaussian noise on the executed action so the data covers states beside their path); every round of roll-outs
joins a buffer of the last few, and the VAE takes minibatch steps on reconstruction + beta KL. Phase 2 is the shared
high-level training (`stages.skills.compose`) with the frozen decoder as the low level: `pretrain: true`
regresses the latent that encodes each env's terrain expert's action, then PPO outputs latents on the `terrains` mix.
"""

from __future__ import annotations

import time
from pathlib import Path

import torch

from stages.artifacts import policy_env_spec
from stages.base import Stage, StageContext, StageOutput
from stages.experts import expert_inputs, expert_terrains, read_experts
from stages.skills.compose import LowLevel, metrics, train_high_level, write_composed
from stages.rl_config import GAUSSIAN_CLASS, TERRAIN_GROUP
from stages.teacher import teacher_state_dict
from stages.training import EpisodeTracker, save_atomic, stage_threads
from stages.vae.config import VAEConfig

DECODER_CLASS = "stages.vae.model:LatentDecoder"
LABELS_CLASS = "stages.vae.model:LatentLabels"
VAE, VAE_FILE = "vae", "vae.pt"


def train_vae(ctx: StageContext, cfg: VAEConfig, experts, inputs, terrains: dict[str, float]):
    """The motion VAE on the experts' roll-outs (resumable); returns it and its curve rows."""
    from sim.env import ParkourEnv
    from stages.models_io import check_layout, load_checkpoint
    from stages.teacher import MultiExpertTeacher
    from stages.vae.model import STATE_GROUP, MotionVAE

    s = cfg.vae
    torch.manual_seed(cfg.seed)
    # no depth rendered: only the experts act here
    env = ParkourEnv(stage_threads(cfg.env_config(terrains, tuple(g for e in experts for g in e.spec["obs_groups"]),
                                                  high_level=False), ctx))
    obs = env.get_observations()
    for a, e in zip(inputs, experts):
        check_layout(e.spec, obs, f"vae: expert {a.ref}", env.actuation)
    groups = list(dict.fromkeys([g for e in experts for g in e.spec["obs_groups"]] + [TERRAIN_GROUP]))
    teacher = MultiExpertTeacher(obs, {"teacher": groups}, "teacher", 12, [e.spec for e in experts],
                                 list(env.world.terrain_names)).eval()
    teacher.load_state_dict(teacher_state_dict(experts), strict=True)
    vae = MotionVAE(int(obs[STATE_GROUP].shape[-1]), s.latent_dim, s.hidden_dims)
    optimizer = torch.optim.Adam(vae.parameters(), lr=s.learning_rate)
    gen = torch.Generator().manual_seed(cfg.seed)
    path = Path(ctx.workdir) / VAE_FILE
    start, curves = 0, []
    if path.exists():
        saved = load_checkpoint(path)
        vae.load_state_dict(saved["vae"])
        optimizer.load_state_dict(saved["optimizer"])
        start, curves = saved["iter"], saved["curves"]
    buffer: list[tuple[torch.Tensor, torch.Tensor]] = []  # not kept on resume: it refills in a few rounds
    tracker = EpisodeTracker(list(env.world.terrain_names))
    for it in range(start, s.iterations):
        t0 = time.perf_counter()
        obs = _roll_out(teacher, env, obs, buffer, tracker, s, gen)
        with torch.no_grad():  # outside inference mode: the statistics take part in the updates' graphs
            vae.low.normalizer.update(torch.cat([b[0] for b in buffer[-s.num_steps_per_env:]]))
        buffer = buffer[-s.buffer_iterations * s.num_steps_per_env:]
        logs = _update(vae, optimizer, buffer, s, gen)
        steps = s.num_steps_per_env * env.num_envs
        row = {"phase": VAE, "iteration": it, "steps_per_s": steps / (time.perf_counter() - t0),
               **{f"loss_{k}": v for k, v in logs.items()},
               **{f"success_{k}": v for k, v in tracker.rates().items()}}
        tracker.clear()
        curves.append(row)
        ctx.log_metrics({k: v for k, v in row.items() if isinstance(v, float)}, step=len(curves))
        ctx.progress(it + 1, s.iterations, loss_reconstruction=logs["reconstruction"])
        if (it + 1) % cfg.checkpoint_every == 0 or it + 1 == s.iterations:
            save_atomic({"vae": vae.state_dict(), "optimizer": optimizer.state_dict(), "iter": it + 1,
                         "curves": curves}, path)
    return vae.eval(), curves


def _roll_out(teacher, env, obs, buffer: list, tracker: EpisodeTracker, s, gen: torch.Generator):
    """`s.num_steps_per_env` steps of the experts acting with Gaussian noise on their labels; each step's (state,
    expert action) appended to `buffer`. Returns the last observations."""
    from stages.vae.model import STATE_GROUP

    with torch.inference_mode():
        for _ in range(s.num_steps_per_env):
            actions = teacher(obs)
            buffer.append((obs[STATE_GROUP].clone(), actions.clone()))
            noise = torch.randn(actions.shape, generator=gen) * s.action_noise_std
            obs, _, _, extras = env.step(actions + noise)
            tracker.add(extras)
    return obs


def _update(vae, optimizer, buffer: list, s, gen: torch.Generator) -> dict[str, float]:
    """`s.updates_per_iteration` minibatch steps of the VAE's loss on the buffer; the mean of each loss part."""
    states = torch.cat([b[0] for b in buffer])
    targets = torch.cat([b[1] for b in buffer])
    logs = {"reconstruction": 0.0, "kl": 0.0}
    for _ in range(s.updates_per_iteration):
        idx = torch.randint(len(states), (min(s.batch_size, len(states)),), generator=gen)
        loss, parts = vae.loss(states[idx], targets[idx], s.kl_coef, gen)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        for k, v in parts.items():
            logs[k] += v / s.updates_per_iteration
    return logs


class VAEStage(Stage):
    kind = "vae"
    Config = VAEConfig

    def run(self, ctx: StageContext) -> StageOutput:
        cfg: VAEConfig = self.config
        inputs = expert_inputs(ctx, self.kind)
        experts = read_experts(inputs)
        terrains = cfg.pretrain_terrains or expert_terrains(experts)
        ctx.log_params({"terrains": ",".join(cfg.terrains), "experts": ",".join(e.name for e in experts),
                        "pretrain": cfg.pretrain, "num_envs": cfg.num_envs, "iterations": cfg.iterations,
                        "latent_dim": cfg.vae.latent_dim, "kl_coef": cfg.vae.kl_coef})
        vae, curves = train_vae(ctx, cfg, experts, inputs, terrains)
        s = cfg.vae
        vae_kwargs = {"latent_dim": s.latent_dim, "hidden_dims": list(s.hidden_dims)}
        low = LowLevel(
            cfg={"class_name": DECODER_CLASS, **vae_kwargs}, state_dict=vae.low.state_dict(),
            teacher_class=LABELS_CLASS, teacher_kwargs={"vae": vae_kwargs},
            teacher_state={**teacher_state_dict(experts), **{f"vae.{k}": v for k, v in vae.state_dict().items()}},
            distribution=lambda std, learn: {"class_name": GAUSSIAN_CLASS, "init_std": std, "std_type": "scalar",
                                             "learn_std": learn})
        trained = train_high_level(ctx, cfg, experts, inputs, low, terrains, curves)
        out = Path(ctx.output_dir)
        infos = write_composed(out, cfg, trained, low)
        torch.save({"vae": vae.state_dict(), "kwargs": vae_kwargs}, out / VAE_FILE)  # the encoder too, for reuse
        curves = trained["curves"]
        m = metrics(curves, cfg.success_window)
        m.update({f"vae_{k}": float(v) for k, v in curves_last(curves, VAE).items()})
        return StageOutput(kind="vae", path=out, terrains=tuple(cfg.terrains), env_spec=policy_env_spec(infos),
                           metrics=m, metadata={"parents": [a.ref for a in inputs], "pretrain": cfg.pretrain})


def curves_last(curves: list[dict], phase: str) -> dict[str, float]:
    rows = [r for r in curves if r.get("phase") == phase]
    return {k: v for k, v in (rows[-1] if rows else {}).items() if k.startswith("loss_")}
