"""The skill-combination baselines (hierarchical expert selector, VAE latent policy) on the real env and stages."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from orchestrator.context import WorkerContext
from stages.base import InputArtifact
from stages.policy import read_policy
from stages.export import export_policy, layout_obs
from stages.skills.compose import COMPOSED_CLASS, PPO, PRETRAIN, WARMUP
from stages.hierarchical.config import HierarchicalConfig
from stages.hierarchical.model import RESIDUAL_DIM, SkillDistribution, shifted_command
from stages.hierarchical.stage import HierarchicalStage
from stages.models_io import load_checkpoint
from stages.vae.config import VAEConfig
from stages.vae.stage import VAE, VAE_FILE, VAEStage
from test_stage_distill import SMOKE_ENV, TINY_STUDENT, make_expert

pytestmark = pytest.mark.usefixtures("one_torch_thread")  # conftest: as the stages run torch

COMMON = {"num_envs": 8, "iterations": 2, "env": SMOKE_ENV, "student": TINY_STUDENT, "pretrain_iterations": 2,
          "terrains": {"walk": 0.4, "climb": 0.4, "parkour_line": 0.2},  # a new terrain no expert covers
          "distill": {"num_steps_per_env": 8, "gradient_length": 4}, "ppo": {"num_steps_per_env": 8}}
TINY_VAE = {"iterations": 2, "num_steps_per_env": 8, "batch_size": 64, "latent_dim": 4, "hidden_dims": [32]}


@pytest.fixture(scope="module")
def experts(tmp_path_factory) -> list[InputArtifact]:
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("experts")
    return [make_expert(root, "walk"), make_expert(root, "climb")]


def hierarchical(workdir: Path, experts, **over):
    cfg = HierarchicalConfig(**{**COMMON, "pretrain": True, "critic_warmup_iterations": 1, **over})
    return HierarchicalStage(cfg).run(WorkerContext(workdir, {"experts": experts}, 1))


@pytest.fixture(scope="module")
def hier(tmp_path_factory, experts):
    torch.set_num_threads(1)
    return hierarchical(tmp_path_factory.mktemp("hier") / "work", experts)


@pytest.fixture(scope="module")
def vae(tmp_path_factory, experts):  # from scratch: no pre-training
    torch.set_num_threads(1)
    cfg = VAEConfig(**COMMON, vae=TINY_VAE)
    return VAEStage(cfg).run(WorkerContext(tmp_path_factory.mktemp("vae") / "work", {"experts": experts}, 1))


def _phases(out) -> list[str]:
    return [row["phase"] for row in load_checkpoint(Path(out.path) / "policy.pt")["infos"]["curves"]]


def _random_obs(artifact, batch: int = 5, seed: int = 0):
    obs = layout_obs(artifact, batch)
    gen = torch.Generator().manual_seed(seed)
    for g in artifact.obs_groups:
        obs[g] = torch.rand(obs[g].shape, generator=gen) + 0.2 if g == "depth" else torch.randn(obs[g].shape,
                                                                                                generator=gen)
    return obs


# --- the high level's action ------------------------------------------------------------------------------------------

def test_skill_distribution_is_a_categorical_choice_times_a_gaussian_residual():
    dist = SkillDistribution(3 + RESIDUAL_DIM, num_skills=3, init_std=0.5, learn_std=False)
    out = torch.tensor([[2.0, 0.0, -1.0, 0.1, 0.2, 0.3, 0.4]])
    dist.update(out)
    torch.manual_seed(0)
    samples = torch.cat([dist.sample() for _ in range(2000)])
    assert set(samples[:, :3].sum(-1).tolist()) == {1.0}  # one-hot skill
    share = samples[:, :3].mean(0)
    torch.testing.assert_close(share, torch.softmax(out[0, :3], -1), atol=0.03, rtol=0)
    want = torch.log_softmax(out[0, :3], -1)[1] + torch.distributions.Normal(out[0, 3:], 0.5).log_prob(
        torch.zeros(4)).sum()
    got = dist.log_prob(torch.tensor([[0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]]))
    torch.testing.assert_close(got, want.reshape(1))
    assert dist.kl_divergence(dist.params, dist.params).item() == pytest.approx(0.0, abs=1e-6)
    other = SkillDistribution(7, num_skills=3, init_std=0.5, learn_std=False)
    other.update(torch.tensor([[0.0, 2.0, -1.0, 0.1, 0.2, 0.3, 0.4]]))
    assert dist.kl_divergence(dist.params, other.params).item() > 0.1


def test_the_command_residual_moves_target_heading_and_time():
    command = torch.tensor([[1.0, 2.0, 0.5, 0.0, 1.0, 4.0]])  # target (1, 2, 0.5), heading error 0, 4 s left
    assert torch.equal(shifted_command(command, torch.zeros(1, 4), torch.ones(4)), command)
    moved = shifted_command(command, torch.tensor([[0.5, -1.0, 0.25, 1.0]]), torch.tensor([2.0, 1.0, 2.0, 1.0]))
    torch.testing.assert_close(moved, torch.tensor([[2.0, 1.0, 0.5, torch.sin(torch.tensor(0.5)),
                                                     torch.cos(torch.tensor(0.5)), 5.0]]))


# --- the hierarchical stage -------------------------------------------------------------------------------------------

def test_hierarchical_artifact_has_its_kind_the_experts_as_parents_and_all_phases(hier, experts):
    assert hier.kind == "hierarchical" and hier.metadata["parents"] == [e.ref for e in experts]
    assert _phases(hier) == [PRETRAIN] * 2 + [WARMUP] + [PPO] * 2  # one curve: the budget's every iteration
    assert "pretrain_loss" in hier.metrics
    info = load_checkpoint(Path(hier.path) / "policy.pt")["infos"]["policy"]
    assert info["kind"] == "student" and info["model_cfg"]["class_name"] == COMPOSED_CLASS
    assert info["obs_groups"] == ["proprio", "command", "depth", "elevation_fine"]  # the experts read the map
    assert hier.terrains == ("walk", "climb", "parkour_line")


def test_the_executed_action_is_the_chosen_experts_for_the_shifted_command(hier, experts):
    artifact = read_policy(hier.path)
    obs = _random_obs(artifact, 64)
    model = artifact.build(obs).model
    with torch.no_grad():
        high = model.high(obs)
        model.reset(torch.ones(64, dtype=torch.bool))
        actions = model(obs)
        chosen = high[:, :2].argmax(-1)
        shifted = obs.clone()
        shifted["command"] = shifted_command(obs["command"], high[:, 2:], model.low.residual_scale)
        by_expert = [read_policy(e.path).build(shifted).model(shifted) for e in experts]
    assert set(chosen.tolist()) == {0, 1}  # random observations: both experts get picked somewhere
    for k, want in enumerate(by_expert):
        torch.testing.assert_close(actions[chosen == k], want[chosen == k])
    # the experts are frozen: their weights in the artifact are the expert artifacts' own
    for k, e in enumerate(experts):
        own = load_checkpoint(Path(e.path) / "policy.pt")["actor_state_dict"]
        for key, v in own.items():
            torch.testing.assert_close(artifact.state_dict[f"low.experts.{k}.{key}"], v)


def test_pretraining_teaches_the_one_hot_of_the_terrains_expert(tmp_path, experts):
    out = hierarchical(tmp_path / "h", experts, pretrain_iterations=12, iterations=0, critic_warmup_iterations=0,
                       terrains={"walk": 0.5, "climb": 0.5}, distill={"num_steps_per_env": 8, "gradient_length": 8,
                                                                      "learning_rate": 3e-3})
    rows = [r for r in load_checkpoint(Path(out.path) / "policy.pt")["infos"]["curves"] if r["phase"] == PRETRAIN]
    last = sum(r["loss_behavior"] for r in rows[-4:]) / 4  # cross-entropy towards the label (noisy: DAgger batches)
    assert last < 0.75 * rows[0]["loss_behavior"]


def test_a_finished_stage_reruns_from_its_checkpoint(hier, experts, tmp_path):
    again = hierarchical(Path(hier.path).parent, experts)  # the same work directory: nothing is trained again
    a, b = read_policy(hier.path), read_policy(again.path)
    assert a.state_dict.keys() == b.state_dict.keys()
    assert all(torch.equal(a.state_dict[k], b.state_dict[k]) for k in a.state_dict)
    assert _phases(again) == _phases(hier)


def test_non_expert_inputs_are_refused_by_name(tmp_path, hier):
    wrong = [InputArtifact("h", 1, "hierarchical", Path(hier.path), hier.terrains)]
    with pytest.raises(ValueError, match=r"hierarchical: inputs.experts must be expert artifacts; got \['h@v1"):
        HierarchicalStage(HierarchicalConfig(**COMMON)).run(WorkerContext(tmp_path, {"experts": wrong}, 1))


# --- the VAE stage ----------------------------------------------------------------------------------------------------

def test_vae_artifact_has_its_kind_parents_and_the_vae_before_ppo(vae, experts):
    assert vae.kind == "vae" and vae.metadata["parents"] == [e.ref for e in experts]
    assert _phases(vae) == [VAE] * 2 + [PPO] * 2  # from scratch: no pre-training rows
    assert "vae_loss_reconstruction" in vae.metrics
    info = load_checkpoint(Path(vae.path) / "policy.pt")["infos"]["policy"]
    assert info["obs_groups"] == ["proprio", "command", "depth"]  # the decoder reads proprioception only


def test_the_latent_policy_drives_the_frozen_decoder(vae):
    artifact = read_policy(vae.path)
    saved = torch.load(Path(vae.path) / VAE_FILE, weights_only=False)["vae"]
    for key, v in artifact.state_dict.items():
        if key.startswith("low."):  # unchanged by PPO
            torch.testing.assert_close(v, saved[key])
    obs = _random_obs(artifact)
    model = artifact.build(obs).model
    with torch.no_grad():
        z = model.high(obs)
        model.reset(torch.ones(5, dtype=torch.bool))
        actions = model(obs)
        want = model.low.decoder(torch.cat([z, model.low.normalizer(obs["proprio"])], -1))
    assert z.shape == (5, TINY_VAE["latent_dim"])
    torch.testing.assert_close(actions, want)


def test_the_motion_vae_learns_to_reconstruct_actions_from_state_and_latent():
    from stages.vae.model import MotionVAE

    gen = torch.Generator().manual_seed(0)
    proprio = torch.randn(512, 45, generator=gen)
    skill = torch.randint(0, 3, (512,), generator=gen)  # three "experts": different maps of the same state
    maps = torch.randn(3, 45, 12, generator=gen) * 0.3
    actions = torch.einsum("nd,nda->na", proprio, maps[skill])
    vae = MotionVAE(45, latent_dim=4, hidden_dims=[64, 64])
    vae.low.normalizer.update(proprio)
    opt = torch.optim.Adam(vae.parameters(), lr=3e-3)
    first = None
    for _ in range(300):
        loss, parts = vae.loss(proprio, actions, 1e-3, gen)
        first = first or parts["reconstruction"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert parts["reconstruction"] < 0.1 * first


# --- evaluation and export --------------------------------------------------------------------------------------------

def test_the_evaluate_stage_loads_both_baselines(hier, vae, tmp_path):
    from stages.evaluate.config import EvaluateConfig
    from stages.evaluate.stage import EvaluateStage

    policies = [InputArtifact("hier", 1, "hierarchical", Path(hier.path)), InputArtifact("vae", 1, "vae",
                                                                                          Path(vae.path))]
    cfg = EvaluateConfig(terrains=["walk"], difficulty=0.5, episodes=2, num_envs=2, tiles=1)
    out = EvaluateStage(cfg).run(WorkerContext(tmp_path, {"policies": policies}, 1))
    assert set(out.metadata["per_policy"]) == {"hier@v1", "vae@v1"}
    assert all(0.0 <= r["walk"] <= 1.0 for r in out.metadata["per_policy"].values())


@pytest.mark.parametrize("which", ["hier", "vae"])
def test_onnx_export_holds_the_low_level_and_matches_the_live_policy(which, request, tmp_path):
    import onnx
    from onnx.reference import ReferenceEvaluator  # onnxruntime is not installed; onnx's evaluator runs the graph

    out = request.getfixturevalue(which)
    artifact = read_policy(out.path)
    path = export_policy(out.path, "onnx", tmp_path / "policy.onnx")
    onnx.checker.check_model(onnx.load(str(path)), full_check=True)
    meta = json.loads((tmp_path / "policy.export.json").read_text())
    names = [i["name"] for i in meta["inputs"]]
    extra = ["elevation_fine"] if which == "hier" else []
    assert names == ["proprio", "command", "depth", *extra, "h", "c"]
    session = ReferenceEvaluator(str(path))
    model = artifact.build(layout_obs(artifact, 3)).model
    state = [d if d != "batch" else 3 for d in meta["state"]["h"]]
    h, c = torch.zeros(state), torch.zeros(state)
    model.reset(torch.ones(3, dtype=torch.bool))
    for step in range(3):  # the recurrent state goes round through the graph's outputs
        obs = _random_obs(artifact, 3, seed=step)
        with torch.no_grad():
            want = model(obs)
        feed = {n: obs[n].numpy() for n in names[:-2]} | {"h": h.numpy(), "c": c.numpy()}
        actions, _, h, c = (torch.as_tensor(x) for x in session.run(None, feed))
        torch.testing.assert_close(actions, want, atol=1e-5, rtol=1e-5)


# --- the pipelines ----------------------------------------------------------------------------------------------------

ROOT = Path(__file__).resolve().parents[1]


def test_the_smoke_pipeline_trains_and_evaluates_both_baselines_on_its_experts():
    from orchestrator.loader import load_pipeline

    p = load_pipeline(ROOT / "tests" / "fixtures" / "smoke.yaml")
    experts = {s for s in p.order if p.stages[s].kind == "expert"}
    for kind in ("hierarchical", "vae"):
        stage = next(s for s in p.stages.values() if s.kind == kind)
        assert {r.stage for r in stage.inputs["experts"]} == experts
        assert stage.config.iterations <= 2 and stage.config.num_envs <= 8  # a couple of iterations each
    evaluate = next(s for s in p.stages.values() if s.kind == "evaluate")
    assert {"hierarchical", "vae"} <= set(evaluate.upstream())


def test_baselines_pipeline_gives_every_method_both_starts_the_same_experts_and_budget():
    from orchestrator.loader import load_pipeline

    p = load_pipeline(ROOT / "pipelines" / "baselines.yaml")
    kinds = {s.id: s.kind for s in p.stages.values()}
    arms = {"hier_pre": True, "hier_scratch": False, "vae_pre": True, "vae_scratch": False}
    imports = {s for s, k in kinds.items() if k == "import"}
    for sid, pre in arms.items():
        st = p.stages[sid]
        assert {r.stage for r in st.inputs["experts"]} == imports and st.config.pretrain is pre
    distill, finetune = p.stages["distill"], p.stages["finetune"]
    assert {r.stage for r in distill.inputs["experts"]} == imports and finetune.upstream() == ["distill"]
    assert p.stages["rl_scratch"].upstream() == ["rl_init"] and p.stages["rl_init"].config.iterations == 1
    rl = {sid: p.stages[sid].config.critic_warmup_iterations + p.stages[sid].config.iterations
          for sid in [*arms, "finetune", "rl_scratch"]}
    assert len(set(rl.values())) == 1, rl  # one RL budget
    pre = {p.stages[s].config.pretrain_iterations for s in ("hier_pre", "vae_pre")} | {distill.config.iterations}
    assert len(pre) == 1  # one pre-training budget
    mix = {s: dict(p.stages[s].config.terrains) for s in [*arms, "finetune", "rl_scratch"]}
    assert len({json.dumps(m, sort_keys=True) for m in mix.values()}) == 1  # one fine-tuning mix
    evals = [s for s in p.stages.values() if s.kind == "evaluate"]
    assert sorted(e.config.difficulty for e in evals) == [0.5, 1.0]
    # the committed experts' joint PD reaches every stage that runs them (a stage refuses other gains)
    assert {p.stages[s].config.env.pd_stiffness for s in p.order if kinds[s] != "import"} == {150.0}
    assert all(set(e.upstream()) >= {*arms, "finetune", "rl_scratch"} for e in evals)


@pytest.mark.slow
def test_the_smoke_pipeline_runs(store_home):
    from orchestrator.engine import Engine
    from orchestrator.loader import load_pipeline
    from registry import Registry

    report = Engine(load_pipeline(ROOT / "tests" / "fixtures" / "smoke.yaml"), Registry()).run()
    assert report.ok, [(o.id, o.status) for o in report.stages]
    reg = Registry()
    for kind in ("hierarchical", "vae"):
        rec = reg.resolve(f"smoke_{kind}@latest")
        assert rec.kind == kind and sorted(rec.parents) == sorted(
            reg.resolve(f"smoke_expert_{t}@latest").ref for t in ("walk", "climb", "low_wall"))


def test_the_report_compares_the_methods_per_terrain_set_and_start(tmp_path):
    from orchestrator.loader import load_pipeline
    from orchestrator.report.build import ReportArtifact, write_report
    from orchestrator.report.compare import Comparison, rl_curves

    p = load_pipeline(ROOT / "pipelines" / "baselines.yaml")
    spec = p.spec.report.compare
    assert set(spec.methods) == {"distill + fine-tune", "hierarchical", "VAE"}
    arts, labels, cells = {}, {}, []
    for n, (sid, stage) in enumerate(p.stages.items()):
        d = arts.setdefault(sid, tmp_path / sid)
        d.mkdir()
        if stage.kind in ("finetune", "hierarchical", "vae"):  # the pre-training rows are left out of the curves
            rows = ["phase,success_walk,success_climb", "pretrain,0.9,0.9", "ppo,0.2,0.4", "ppo,0.4,"]
            (d / "curves.csv").write_text("\n".join(rows) + "\n")
            labels[sid] = f"{stage.artifact_name}@v1"
            cells += [{"policy": sid, "terrain": t, "success_rate": (n % 5) / 10 + (0.1 if t == "jump" else 0.0),
                       "episodes": 10, "successes": 1}
                      for t in ("walk", "climb", "jump", "parkour_line", "gap_climb", "climb_down_stones")]
    for sid in ("evaluate_50", "evaluate_100"):
        (arts[sid] / "matrix.json").write_text(json.dumps(cells))
        (arts[sid] / "config.json").write_text(json.dumps({"policies": labels}))
    curves = rl_curves(arts["hier_pre"])
    assert curves["walk"].tolist() == [0.2, 0.4] and curves["climb"][0] == 0.4 and not curves["climb"][1] == 0.4
    cmp = Comparison({m: {s: (p.stages[sid].artifact_name, arts[sid]) for s, sid in arms.items()}
                      for m, arms in spec.methods.items()}, dict(spec.terrain_sets))
    found = [ReportArtifact(sid, "evaluation", arts[sid]) for sid in ("evaluate_50", "evaluate_100")]
    md = write_report(found, tmp_path / "report", "baselines", media=False, compare=cmp).read_text()
    assert (tmp_path / "report" / "comparison.png").stat().st_size > 10_000
    n = list(p.stages).index("vae_scratch")
    base = 100 * ((n % 5) / 10)
    row = f"| VAE | from scratch | {base + 100 / 30:.0f} | {base:.0f} | {base:.0f} | {base:.0f} |"
    assert "## Comparison of methods" in md and md.count(row) == 2  # one table per evaluation
    html = (tmp_path / "report" / "report.html").read_text()
    assert 'alt="comparison of methods" src="data:image/png;base64,' in html and "<td class=t>VAE</td>" in html


def test_a_comparison_naming_a_missing_stage_is_a_one_line_error(tmp_path):
    from orchestrator.errors import PipelineError
    from orchestrator.loader import load_pipeline

    text = (ROOT / "pipelines" / "baselines.yaml").read_text().replace("from scratch: vae_scratch}",
                                                                        "from scratch: vae_scrach}")
    bad = tmp_path / "pipelines" / "baselines.yaml"
    bad.parent.mkdir()
    bad.write_text(text)
    (tmp_path / "pipelines" / "profiles").symlink_to(ROOT / "pipelines" / "profiles")
    (tmp_path / "checkpoints").symlink_to(ROOT / "checkpoints")
    with pytest.raises(PipelineError) as err:
        load_pipeline(bad)
    assert "report.compare.methods.VAE.from scratch" in str(err.value) and "vae_scrach" in str(err.value)
    assert "\n" not in str(err.value)
