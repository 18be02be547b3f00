"""rsl_rl 6.1 runner configs for the three training stages, built from our pydantic settings (`stages.settings.
PPOSettings`, shared with the expert config, plus the student / distillation / fine-tuning settings below).

Torch-free at import (stage configs embed these settings and must validate without torch). The dicts returned are what
`OnPolicyRunner(env, cfg, log_dir, device)` (experts, fine-tuning) and `DistillationRunner(...)` (distillation) take;
models are named by `"module:Class"` strings, observation sets follow the paper's Table 1 (`sim.layout`).

Note: rsl_rl's PPO refuses symmetry augmentation with a recurrent actor, so only the (feed-forward) experts use it.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Any, Iterator, Literal

from pydantic import Field, model_validator

from sim.config import FrozenModel
from sim.layout import CRITIC_OBS, EXPERT_OBS, GROUPS, STUDENT_OBS
from stages.settings import PPOSettings  # the shared PPO hyper-parameters (the expert config's `ppo:` block)

PPO_CLASS = "stages.ppo:ExpertPPO"  # rsl_rl PPO less a redundant actor pass (stages/ppo.py)
DISTILLATION_CLASS = "stages.teacher:MultiExpertDistillation"  # rsl_rl Distillation + per-terrain imitation error
MLP_CLASS = "rsl_rl.models:MLPModel"
GAUSSIAN_CLASS = "rsl_rl.modules:GaussianDistribution"
STUDENT_CLASS = "stages.models:StudentModel"
TEACHER_CLASS = "stages.teacher:MultiExpertTeacher"
MIRROR_FUNC = "stages.symmetry:augment"
TERRAIN_GROUP = "terrain_id"
ACTIVATION = "elu"  # actor and critic MLPs (legged_gym); inputs are normalized empirically (rsl_rl)
# what a student reads, by its `perception`: the paper's depth images, or the expert's elevation map (an ablation)
STUDENT_PERCEPTION_OBS: dict[str, tuple[str, ...]] = {"depth": STUDENT_OBS, "elevation": EXPERT_OBS}


class StudentSettings(FrozenModel):
    """The student architecture (kwargs of `stages.models.StudentModel`)."""

    pool: Literal["max", "stride"] = "stride"  # "max": the paper's conv + max-pool, ~8x slower on CPU
    cnn_channels: tuple[int, int, int] = (8, 16, 32)
    cnn_kernels: tuple[int, int, int] = (5, 3, 3)
    cnn_fc_dims: tuple[int, int] = (128, 64)
    cnn_activation: str = "elu"
    memory: str = "lstm"
    memory_hidden_dim: int = Field(128, gt=0)
    memory_num_layers: int = Field(2, gt=0)
    hidden_dims: tuple[int, ...] = (256, 128)  # plus the output layer: the paper's 3-layer ELU MLP
    activation: str = "elu"
    obs_normalization: bool = True
    memory_obs: tuple[str, ...] = ("proprio",)
    reuse_features: bool = True  # encode only depth frames that changed
    # "elevation": the expert's map instead of the depth images, no CNN; put `elevation_fine` in `memory_obs` for the
    # map to reach the memory as the depth features do
    perception: Literal["depth", "elevation"] = "depth"
    head_obs: tuple[str, ...] | None = None  # flat groups the MLP head reads beside the memory's output; None: all
    # a group a decoder predicts from the memory's output (distillation's `reconstruction_coef` weighs its loss)
    reconstruct: str | None = None

    @model_validator(mode="after")
    def _flat_target(self) -> "StudentSettings":
        flat = sorted(g for g in GROUPS if g not in ("depth", TERRAIN_GROUP))
        if self.reconstruct is not None and self.reconstruct not in flat:
            raise ValueError(f"reconstruct: {self.reconstruct!r} is not a flat observation group; choose from {flat}")
        return self


class DistillSettings(FrozenModel):
    """DAgger with rsl_rl's `Distillation`: the student acts with Gaussian noise, truncated BPTT over the rollout."""

    num_steps_per_env: int = Field(24, gt=0)
    learning_rate: float = Field(1e-3, gt=0)
    # 4 epochs of 8-step windows: 12 optimizer steps per iteration instead of rsl_rl's 1 (1 epoch, 24 steps). The
    # update is ~20 % of a laptop iteration; per wall second the imitation loss falls ~10x faster
    num_learning_epochs: int = Field(4, gt=0)
    gradient_length: int = Field(8, gt=0)
    max_grad_norm: float | None = 1.0
    loss_type: Literal["mse", "huber"] = "mse"
    # weight of the student's reconstruction loss (its `reconstruct` group) beside the imitation loss; 0: off
    reconstruction_coef: float = Field(0.0, ge=0)
    action_noise_std: float = Field(0.2, gt=0)  # sigma of the noise added to the student's actions (paper Sec. III-B)

    @model_validator(mode="after")
    def _whole_windows(self) -> DistillSettings:
        steps = self.num_steps_per_env * self.num_learning_epochs
        if steps % self.gradient_length:
            raise ValueError(f"gradient_length {self.gradient_length} must divide num_steps_per_env x "
                             f"num_learning_epochs = {steps} (else rsl_rl silently drops the remainder)")
        return self


# init_std: the pipelines set 0.1 (at 0.15 PPO teaches the student to rely on its noise: sampled actions keep
# climbing, the mean loses it)
_FINETUNE_PPO = PPOSettings(learning_rate=1e-4, schedule="fixed", init_std=0.2, entropy_coef=0.001, symmetry=False)


class FinetuneSettings(FrozenModel):
    """RL fine-tuning of a student: PPO with a fixed learning rate 10x below expert training and a small initial std,
    after a critic warm-up with the actor frozen (its own learning rate and epochs)."""

    ppo: PPOSettings = _FINETUNE_PPO
    warmup_iterations: int = Field(50, ge=0)
    warmup_learning_rate: float = Field(1e-3, gt=0)
    warmup_num_learning_epochs: int = Field(5, gt=0)
    # the critic's own fixed rate after the warm-up; None: it shares the actor's (rsl_rl), schedule included
    critic_learning_rate: float | None = Field(None, gt=0)
    # after each optimizer step the actor moves this fraction of the way back to its start weights (stages.ppo)
    anchor_pull: float = Field(0.0, ge=0, le=1)

    @model_validator(mode="after")
    def _no_symmetry(self) -> FinetuneSettings:
        if self.ppo.symmetry:
            raise ValueError("ppo.symmetry: rsl_rl's symmetry augmentation does not support the recurrent student")
        return self


def _gaussian(init_std: float, learn_std: bool = True) -> dict[str, Any]:
    return {"class_name": GAUSSIAN_CLASS, "init_std": init_std, "std_type": "scalar", "learn_std": learn_std}


def _mlp(hidden_dims: tuple[int, ...], distribution: dict | None = None) -> dict[str, Any]:
    cfg = {"class_name": MLP_CLASS, "hidden_dims": list(hidden_dims), "activation": ACTIVATION,
           "obs_normalization": True}
    if distribution is not None:
        cfg["distribution_cfg"] = distribution
    return cfg


def student_model_cfg(student: StudentSettings, distribution: dict | None) -> dict[str, Any]:
    cfg = {"class_name": STUDENT_CLASS, **{k: list(v) if isinstance(v, tuple) else v
                                          for k, v in student.model_dump().items()}}
    cfg["distribution_cfg"] = distribution
    return cfg


def _ppo_algorithm(ppo: PPOSettings, symmetric: bool) -> dict[str, Any]:
    mirror_loss, augment = ppo.mirror_loss_coeff, ppo.symmetry_augmentation
    return {
        "class_name": PPO_CLASS,
        "num_learning_epochs": ppo.num_learning_epochs, "num_mini_batches": ppo.num_mini_batches,
        "clip_param": ppo.clip_param, "gamma": ppo.gamma, "lam": ppo.lam,
        "value_loss_coef": ppo.value_loss_coef, "entropy_coef": ppo.entropy_coef,
        "learning_rate": ppo.learning_rate, "schedule": ppo.schedule, "desired_kl": ppo.desired_kl,
        "max_grad_norm": ppo.max_grad_norm, "use_clipped_value_loss": getattr(ppo, "use_clipped_value_loss", True),
        "use_mixed_precision": cpu_has_bf16() if ppo.mixed_precision == "auto" else ppo.mixed_precision,
        "rnd_cfg": None,
        "symmetry_cfg": {"data_augmentation_func": MIRROR_FUNC, "use_data_augmentation": augment,
                         "use_mirror_loss": mirror_loss > 0, "mirror_loss_coeff": mirror_loss} if symmetric else None,
        **({"symmetry_fraction": ppo.symmetry_fraction} if symmetric and ppo.symmetry_fraction < 1 else {}),
    }


def cpu_has_bf16(cpuinfo: str = "/proc/cpuinfo") -> bool:
    """Whether the CPU multiplies bf16 natively (AVX-512 BF16 or AMX): elsewhere oneDNN emulates it, slower than
    fp32. Read from the kernel's flags, as torch has no public query for it."""
    try:
        with open(cpuinfo) as f:
            flags = next((line.split(":", 1)[1].split() for line in f if line.startswith("flags")), [])
    except OSError:
        return False
    return bool({"avx512_bf16", "amx_bf16"} & set(flags))


def _runner(num_steps_per_env: int, obs_groups: dict[str, list[str]], **models: dict) -> dict[str, Any]:
    # save_interval only matters to rsl_rl's own `learn()` with a log_dir (the stages checkpoint themselves)
    return {"num_steps_per_env": num_steps_per_env, "save_interval": 50, "obs_groups": obs_groups, **models}


def expert_ppo_cfg(ppo: PPOSettings = PPOSettings(), actor_obs: tuple[str, ...] = EXPERT_OBS) -> dict[str, Any]:
    """Expert: MLP actor on `actor_obs` (proprio + command + elevation_fine); MLP critic on the paper's critic set."""
    return _runner(ppo.num_steps_per_env, {"actor": list(actor_obs), "critic": list(CRITIC_OBS)},
                   algorithm=_ppo_algorithm(ppo, ppo.symmetry),
                   actor=_mlp(ppo.actor_hidden_dims, _gaussian(ppo.init_std)),
                   critic=_mlp(ppo.critic_hidden_dims))


def distill_cfg(distill: DistillSettings, student: StudentSettings, experts: list[dict[str, Any]],
                terrain_names: list[str], start_model_cfg: dict[str, Any] | None = None) -> dict[str, Any]:
    """Multi-expert DAgger: `experts` are `stages.teacher.ExpertCheckpoint.spec`s, `terrain_names` the world's terrain
    list (the index `terrain_id` holds). `start_model_cfg` (a student checkpoint's model cfg) rebuilds that student
    exactly, with the distillation's fixed noise; `student` is then ignored."""
    teacher_obs = list(dict.fromkeys(g for e in experts for g in e["obs_groups"])) + [TERRAIN_GROUP]
    algorithm = {"class_name": DISTILLATION_CLASS, **distill.model_dump(include={
        "num_learning_epochs", "gradient_length", "learning_rate", "max_grad_norm", "loss_type",
        "reconstruction_coef"})}
    teacher = {"class_name": TEACHER_CLASS, "experts": [dict(e) for e in experts],
               "terrain_names": list(terrain_names), "terrain_group": TERRAIN_GROUP}
    student_cfg = _student_actor(student, _gaussian(distill.action_noise_std, learn_std=False), start_model_cfg)
    return _runner(distill.num_steps_per_env, {"student": student_obs(student_cfg), "teacher": teacher_obs},
                   algorithm=algorithm, student=student_cfg, teacher=teacher)


def finetune_cfg(finetune: FinetuneSettings = FinetuneSettings(), student: StudentSettings = StudentSettings(),
                 start_model_cfg: dict[str, Any] | None = None) -> dict[str, Any]:
    """Fine-tuning: the student as PPO actor (state-dict compatible with distillation's), an MLP critic.

    `start_model_cfg` is the starting checkpoint's `infos["policy"]["model_cfg"]`: when given, the actor is rebuilt
    exactly as that student was (settings such as activations do not show in state-dict shapes), with a fresh
    distribution of the fine-tuning init std; `student` is then ignored.
    """
    ppo = finetune.ppo
    actor = _student_actor(student, _gaussian(ppo.init_std), start_model_cfg)
    algorithm = _ppo_algorithm(ppo, False)
    if finetune.critic_learning_rate is not None:
        algorithm["critic_learning_rate"] = finetune.critic_learning_rate
    if finetune.anchor_pull:
        algorithm["anchor_pull"] = finetune.anchor_pull
    return _runner(ppo.num_steps_per_env, {"actor": student_obs(actor), "critic": list(CRITIC_OBS)},
                   algorithm=algorithm, actor=actor, critic=_mlp(ppo.critic_hidden_dims))


def student_obs(model_cfg: dict[str, Any]) -> list[str]:
    """The observation groups a student's model cfg reads (a cfg without `perception` predates it: depth)."""
    return list(STUDENT_PERCEPTION_OBS[model_cfg.get("perception", "depth")])


def student_env_obs(model_cfg: dict[str, Any]) -> tuple[str, ...]:
    """What an env must produce for a student to act and learn: the groups it reads and its decoder's target."""
    return tuple(student_obs(model_cfg)) + tuple(filter(None, [model_cfg.get("reconstruct")]))


def _student_actor(student: StudentSettings, distribution: dict[str, Any],
                   start_model_cfg: dict[str, Any] | None) -> dict[str, Any]:
    """The student from settings, or rebuilt exactly as a start checkpoint's (settings such as activations do not
    show in state-dict shapes) with a fresh distribution."""
    if start_model_cfg is None:
        return student_model_cfg(student, distribution)
    if start_model_cfg.get("class_name") != STUDENT_CLASS:
        raise ValueError(f"the start checkpoint holds {start_model_cfg.get('class_name')!r}, not a student "
                         f"({STUDENT_CLASS})")
    return {**start_model_cfg, "distribution_cfg": distribution}


def hold(module: Any) -> None:
    """Stop a module learning: its parameters get no gradients (Adam skips them) and its empirical normalizers stop
    updating. `critic_warmup` holds the actor for a while; fine-tuning's `frozen` holds parts of it throughout."""
    from rsl_rl.modules import EmpiricalNormalization

    for p in module.parameters():
        p.requires_grad_(False)
    for m in module.modules():
        if isinstance(m, EmpiricalNormalization):
            m.until = int(m.count)  # `update` returns early once count >= until


@contextmanager
def critic_warmup(alg: Any, learning_rate: float | None = None,
                  num_learning_epochs: int | None = None) -> Iterator[None]:
    """Freeze a PPO algorithm's actor (weights and observation statistics) for critic pre-training.

    Actor parameters stop requiring gradients (Adam skips them), its empirical normalizers stop updating, and the
    learning rate / epochs may be overridden (a critic with its own optimizer, `stages.ppo.CriticApartAdam`, takes
    the warm-up rate too); everything is restored on exit. Run `runner.learn(n)` inside.
    """
    from rsl_rl.modules import EmpiricalNormalization

    actor = getattr(alg, "_raw_actor", alg.actor)
    params = list(actor.parameters())
    grads = [p.requires_grad for p in params]
    norms = [m for m in actor.modules() if isinstance(m, EmpiricalNormalization)]
    untils = [m.until for m in norms]
    lr, epochs = alg.learning_rate, alg.num_learning_epochs
    groups = list(alg.optimizer.param_groups)
    if hasattr(alg.optimizer, "critic"):
        groups += alg.optimizer.critic.param_groups
    group_lrs = [g["lr"] for g in groups]
    try:
        hold(actor)
        if learning_rate is not None:
            alg.learning_rate = learning_rate
            for g in groups:
                g["lr"] = learning_rate
        if num_learning_epochs is not None:
            alg.num_learning_epochs = num_learning_epochs
        yield
    finally:
        for p, g in zip(params, grads):
            p.requires_grad_(g)
        for m, u in zip(norms, untils):
            m.until = u
        alg.learning_rate, alg.num_learning_epochs = lr, epochs
        for g, glr in zip(groups, group_lrs):
            g["lr"] = glr
