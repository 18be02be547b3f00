"""Stages on the env's device: a checkpoint written on a GPU resumes, evaluates and fine-tunes on the CPU.

No GPU here: a "GPU checkpoint" is a real checkpoint whose tensors are tagged `cuda:0`, as torch.save writes them
on a GPU (torch refuses to load it on a CPU-only machine unless told where to map it).
"""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import pytest
import torch
from test_stage_evaluate import stand_here  # noqa: F401  (a fixture: a flat terrain, short episodes)

from orchestrator.context import CHECKPOINT_FILE, WorkerContext
from stages.models_io import load_checkpoint

pytestmark = pytest.mark.usefixtures("one_torch_thread")

TINY = dict(terrains={"walk": 1.0}, num_envs=4, eval_episodes=0, env={"num_rows": 1},
            ppo={"num_steps_per_env": 4, "actor_hidden_dims": [16], "critic_hidden_dims": [16],
                 "num_mini_batches": 1, "num_learning_epochs": 1})


def as_if_on_gpu(src: Path, dst: Path) -> Path:
    """A copy of a torch checkpoint with every storage tagged as saved from `cuda:0`."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_STORED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename.endswith("data.pkl"):  # protocol-2 pickle: the location string, memoised once
                assert data.count(b"X\x03\x00\x00\x00cpu") == 1
                data = data.replace(b"X\x03\x00\x00\x00cpu", b"X\x06\x00\x00\x00cuda:0")
            zout.writestr(info, data)
    with pytest.raises(RuntimeError, match="CUDA"):  # what a plain torch.load does with it here
        torch.load(dst, weights_only=False)
    return dst


def test_policy_device_follows_the_physics():
    from types import SimpleNamespace

    from stages.training import policy_device

    assert policy_device(SimpleNamespace(sim_device="cuda")) == "cuda"
    assert policy_device(SimpleNamespace(sim_device="cpu")) == "cpu"
    assert policy_device(SimpleNamespace()) == "cpu"  # a wrapper env without physics of its own


def test_a_gpu_checkpoint_resumes_and_acts_the_same_on_the_cpu(tmp_path):
    from sim.env import ParkourEnv
    from stages.policy import read_policy
    from stages.expert.config import ExpertConfig
    from stages.expert.stage import ExpertStage

    first = ExpertStage(ExpertConfig(**TINY, iterations=1)).run(WorkerContext(tmp_path / "a", {}, 1))
    saved = tmp_path / "a" / CHECKPOINT_FILE
    # the same run, its checkpoint from a GPU: resumed on the CPU, nothing left to train, the same policy
    as_if_on_gpu(saved, tmp_path / "b" / CHECKPOINT_FILE)
    again = ExpertStage(ExpertConfig(**TINY, iterations=1)).run(WorkerContext(tmp_path / "b", {}, 1))
    assert first.metadata == again.metadata == {"backend": "batch", "device": "cpu"}  # what registry show prints
    ours, theirs = (load_checkpoint(Path(o.path) / "policy.pt") for o in (first, again))
    assert theirs["iter"] == 1 and len(theirs["infos"]["curves"]) == 1
    for k, v in ours["actor_state_dict"].items():
        torch.testing.assert_close(theirs["actor_state_dict"][k], v, rtol=0, atol=0)
    assert theirs["actor_state_dict"]["mlp.0.weight"].device.type == "cpu"

    env = ParkourEnv(ExpertConfig(**TINY, iterations=1).env_config())
    obs = env.get_observations()
    act = [read_policy(o.path).build(obs, device="cpu")(obs) for o in (first, again)]
    torch.testing.assert_close(act[1], act[0], rtol=0, atol=0)
    # the evaluation loads the GPU file itself on the CPU (map_location), acting as the CPU-trained policy
    gpu_dir = tmp_path / "gpu_policy"
    as_if_on_gpu(Path(first.path) / "policy.pt", gpu_dir / "policy.pt")
    gpu_policy = read_policy(gpu_dir).build(obs, device="cpu")
    torch.testing.assert_close(gpu_policy(obs), act[0], rtol=0, atol=0)
    assert gpu_policy(obs).device.type == "cpu"

    # and it trains on: a second iteration from the GPU checkpoint
    as_if_on_gpu(saved, tmp_path / "c" / CHECKPOINT_FILE)
    more = ExpertStage(ExpertConfig(**TINY, iterations=2)).run(WorkerContext(tmp_path / "c", {}, 1))
    curves = load_checkpoint(Path(more.path) / "policy.pt")["infos"]["curves"]
    assert [r["iteration"] for r in curves] == [0, 1]


def test_a_gpu_student_fine_tunes_on_the_cpu(tmp_path):
    from test_stage_evaluate import tiny_expert, tiny_student

    from stages.base import InputArtifact
    from stages.finetune.config import FinetuneConfig
    from stages.finetune.stage import FinetuneStage

    student = tiny_student(tmp_path, tiny_expert(tmp_path))
    gpu_dir = tmp_path / "gpu_student"
    as_if_on_gpu(student / "policy.pt", gpu_dir / "policy.pt")
    for f in student.iterdir():  # the rest of the artifact as it is
        if f.is_file() and f.name != "policy.pt":
            shutil.copy(f, gpu_dir / f.name)
    cfg = FinetuneConfig(terrains={"walk": 1.0}, num_envs=4, critic_warmup_iterations=1, iterations=1,
                         env={"num_rows": 1}, ppo={"num_steps_per_env": 4, "critic_hidden_dims": [16],
                                                   "num_mini_batches": 1, "num_learning_epochs": 1})
    inputs = {"start": InputArtifact("foundation", 1, "foundation", gpu_dir, ("walk",))}
    ctx = WorkerContext(tmp_path / "ft", inputs, 1)
    out = FinetuneStage(cfg).run(ctx)
    curves = load_checkpoint(Path(out.path) / "policy.pt")["infos"]["curves"]
    assert [r["phase"] for r in curves] == ["critic_warmup", "ppo"]
    # its own checkpoint, written on a GPU, resumes here too (nothing left to train)
    as_if_on_gpu(ctx.checkpoint_path(), tmp_path / "ft2" / CHECKPOINT_FILE)
    again = FinetuneStage(cfg).run(WorkerContext(tmp_path / "ft2", inputs, 1))
    redo = load_checkpoint(Path(again.path) / "policy.pt")
    assert len(redo["infos"]["curves"]) == 2


# --- the content key and the registry ---

def _key(env: dict) -> str:
    from orchestrator.keys import content_key
    from stages.expert.config import ExpertConfig

    return content_key("expert", ExpertConfig(env=env), {})


def test_the_key_holds_the_physics_as_it_resolves(monkeypatch):
    import sim.backend_warp

    default = _key({})
    # spelt-out defaults are the default physics: a CPU artifact stays cached however its config says so
    assert _key({"backend": "batch", "device": "cpu"}) == default
    assert _key({"device": "cpu", "num_rows": 1}) == _key({"num_rows": 1}) != default
    warp_cpu, warp_cuda = _key({"backend": "warp"}), _key({"backend": "warp", "device": "cuda"})
    assert len({default, warp_cpu, warp_cuda}) == 3  # their floats differ
    # auto is keyed by what it becomes here: this machine has no GPU (no CUDA device with Warp), then one
    assert not sim.backend_warp.cuda_available()
    assert _key({"device": "auto"}) == default and _key({"backend": "warp", "device": "auto"}) == warp_cpu
    monkeypatch.setattr(sim.backend_warp, "cuda_available", lambda: True)
    assert _key({"device": "auto"}) == _key({"backend": "batch", "device": "auto"}) == warp_cuda


def test_registry_show_prints_backend_and_device(store_home, tmp_path):
    from typer.testing import CliRunner

    from orchestrator.cli import app
    from registry import Registry
    from registry.contract import dir_digest
    from stages.base import StageOutput

    art = tmp_path / "art"
    art.mkdir()
    (art / "policy.pt").write_bytes(b"weights")
    runs = {"gpu_expert": ({"backend": "warp", "device": "cuda"}, {"env": {"device": "auto"}}),  # as recorded
            "old_expert": ({}, {"env": {}}),  # from before the stages recorded it: its config's (the defaults)
            "packed": ({}, {"path": "x"})}  # a kind that ran no simulation: no line
    for name, (metadata, config) in runs.items():
        Registry().register(name=name, output=StageOutput(kind="expert", path=art, terrains=("walk",),
                                                          metadata=metadata),
                            content_key=f"key-{name}", digest=dir_digest(art), parents=[], config=config,
                            stage_kind="expert", stage_id=name, pipeline="p")
    shown = {name: CliRunner().invoke(app, ["registry", "show", name], env={"COLUMNS": "100"}) for name in runs}
    assert all(r.exit_code == 0 for r in shown.values()), {n: r.output for n, r in shown.items()}
    assert "physics: warp on cuda\n" in shown["gpu_expert"].stdout
    assert "physics: batch on cpu\n" in shown["old_expert"].stdout
    assert "physics:" not in shown["packed"].stdout


# --- bench train on a backend and device ---

def _bench_train(*args: str):
    from typer.testing import CliRunner

    from orchestrator.cli import app

    return CliRunner().invoke(app, ["bench", "train", "--num-envs", "4", "--iterations", "1", "--threads", "1",
                                    "--json", *args])


def test_bench_train_prints_backend_and_device():
    import json

    result = _bench_train("--backend", "batch", "--device", "cpu")
    assert result.exit_code == 0, result.output
    row = json.loads(result.stdout.strip().splitlines()[-1])
    assert (row["backend"], row["device"], row["policy_device"]) == ("batch", "cpu", "cpu") and "gpu" not in row
    bad = _bench_train("--device", "cuda")  # before any world is built
    assert bad.exit_code == 2 and "env.device: cuda needs env.backend: warp" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
    no_gpu = _bench_train("--backend", "warp", "--device", "cuda")  # this machine: no GPU (or no gpu extra)
    said = no_gpu.stderr.strip()
    assert no_gpu.exit_code == 2 and len(said.splitlines()) == 1 and said.startswith("error: ")
    assert "Warp finds no CUDA GPU" in said or "pip install -e '.[gpu]'" in said  # the extra missing


@pytest.mark.warp
def test_bench_train_on_warp_cpu():
    import json

    pytest.importorskip("mujoco_warp", reason="the gpu extra: pip install -e '.[gpu]'")
    result = _bench_train("--backend", "warp", "--device", "cpu")
    assert result.exit_code == 0, result.output
    row = json.loads(result.stdout.strip().splitlines()[-1])
    assert (row["backend"], row["device"], row["policy_device"]) == ("warp", "cpu", "cpu")
    assert row["physics_steps_per_s"] > 0 and row["collect_steps_per_s"] > 0  # a second warp backend as yardstick


@pytest.mark.warp
def test_expert_distill_finetune_evaluate_on_warp(stand_here, tmp_path):
    """Every stage on the warp backend (Warp's CPU device here: the policies stay on the CPU), 2 iterations each."""
    from stages.base import InputArtifact
    from stages.distill.config import DistillConfig
    from stages.distill.stage import DistillStage
    from stages.evaluate.config import EvaluateConfig
    from stages.evaluate.stage import EvaluateStage
    from stages.expert.config import ExpertConfig
    from stages.expert.stage import ExpertStage
    from stages.finetune.config import FinetuneConfig
    from stages.finetune.stage import FinetuneStage

    pytest.importorskip("mujoco_warp", reason="the gpu extra: pip install -e '.[gpu]'")
    warp, terrains = {"num_rows": 1, "backend": "warp", "device": "cpu"}, {stand_here: 1.0}
    ppo = {**TINY["ppo"], "num_learning_epochs": 1}
    expert = ExpertStage(ExpertConfig(terrains=terrains, num_envs=4, iterations=2, eval_episodes=0, env=warp,
                                      ppo=ppo)).run(WorkerContext(tmp_path / "expert", {}, 1))
    experts = [InputArtifact("expert", 1, "expert", expert.path, (stand_here,))]
    student = DistillStage(DistillConfig(num_envs=4, iterations=2, env=warp,
                                         distill={"num_steps_per_env": 4, "gradient_length": 4},
                                         student={"cnn_channels": [4, 8, 8], "cnn_fc_dims": [32, 16],
                                                  "memory_hidden_dim": 16, "hidden_dims": [16]})
                           ).run(WorkerContext(tmp_path / "distill", {"experts": experts}, 1))
    start = {"start": InputArtifact("distill", 1, "foundation", student.path, (stand_here,))}
    tuned = FinetuneStage(FinetuneConfig(terrains=terrains, num_envs=4, critic_warmup_iterations=1, iterations=1,
                                         env=warp, ppo={k: v for k, v in ppo.items() if k != "actor_hidden_dims"})
                          ).run(WorkerContext(tmp_path / "finetune", start, 1))
    for out in (expert, student, tuned):
        assert (out.metadata["backend"], out.metadata["device"]) == ("warp", "cpu")
    policies = [*experts, start["start"], InputArtifact("finetune", 1, "finetuned", tuned.path, (stand_here,))]
    on_warp = {k: v for k, v in warp.items() if k != "num_rows"}  # the evaluation sets its own rows
    table = EvaluateStage(EvaluateConfig(terrains=[stand_here], episodes=2, num_envs=2, env=on_warp)).run(
        WorkerContext(tmp_path / "evaluate", {"policies": policies}, 1))
    rates = [table.metrics[f"success/{p.name}/{stand_here}"] for p in policies]
    assert len(rates) == 3 and all(0.0 <= r <= 1.0 for r in rates)
