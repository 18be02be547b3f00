"""Evaluate stage, Table-3 matrix, `parkour evaluate --json` and `parkour report` on an untrained tiny expert;
policies side by side in one env (constant-action policies on a terrain where standing still succeeds), reseeding
in place, and resuming from the cells file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from typer.testing import CliRunner

from orchestrator.context import WorkerContext
from stages.base import InputArtifact
from stages.evaluate.cells import CELLS_FILE, CellRecord, CellStore
from stages.evaluate.config import EvaluateConfig
from stages.evaluate.table import Cell, SuccessMatrix


def tiny_expert(root: Path) -> Path:
    """One-iteration walk expert with tiny nets (~5 s): a real artifact directory to evaluate and export."""
    from stages.expert.config import ExpertConfig
    from stages.expert.stage import ExpertStage

    cfg = ExpertConfig(terrains={"walk": 1.0}, num_envs=4, iterations=1, eval_episodes=0, env={"num_rows": 1},
                       ppo={"num_steps_per_env": 4, "actor_hidden_dims": [16], "critic_hidden_dims": [16],
                            "num_mini_batches": 1, "num_learning_epochs": 1})
    out = ExpertStage(cfg).run(WorkerContext(root / "expert_walk", {}, 1))
    return Path(out.path)


def tiny_student(root: Path, expert: Path) -> Path:
    """Two distillation iterations of a tiny depth student (~5 s): a real recurrent student artifact."""
    from stages.distill.config import DistillConfig
    from stages.distill.stage import DistillStage

    cfg = DistillConfig(num_envs=4, iterations=2, env={"num_rows": 1},
                        distill={"num_steps_per_env": 4, "gradient_length": 4},
                        student={"cnn_channels": [4, 8, 8], "cnn_fc_dims": [32, 16], "memory_hidden_dim": 16,
                                 "hidden_dims": [16]})
    experts = [InputArtifact("expert_walk", 1, "expert", expert, ("walk",))]
    return Path(DistillStage(cfg).run(WorkerContext(root / "distill", {"experts": experts}, 1)).path)


@pytest.fixture(scope="module")
def expert_dir(tmp_path_factory) -> Path:
    return tiny_expert(tmp_path_factory.mktemp("eval"))


class Constant:
    """A policy with one constant action that records the batches it acts on and the reset masks it gets."""

    def __init__(self, value: float):
        self.value, self.batches, self.resets = value, [], []

    def __call__(self, obs) -> torch.Tensor:
        self.batches.append(obs.batch_size[0])
        return torch.full((obs.batch_size[0], 12), self.value)

    def reset(self, dones: torch.Tensor) -> None:
        self.resets.append(dones.clone())


@pytest.fixture
def stand_here(parkour_home, tmp_path) -> str:
    """A flat user terrain whose goal is the spawn pose: standing still (zero action) succeeds, flailing does not."""
    import yaml

    from terrains.catalogue import register_user_terrain

    spec = tmp_path / "stand_here.yaml"
    spec.write_text(yaml.safe_dump({"generator": "walk", "params": {
        "goal_x": -2.75, "spawn_yaw_bounds": [0, 0], "goal_heading_bounds": [0, 0], "time_margin": 0.0,
        "roughness_range": [0, 0]}}))
    register_user_terrain("stand_here", spec=spec)
    return "stand_here"


def _run_slices(cfg: EvaluateConfig, terrain: str, policies: list) -> list:
    from stages.rollout import success_rates
    from stages.evaluate.courses import CoursePlan
    from stages.evaluate.runner import make_env, reseed

    env = make_env(cfg.env_config(terrain, ("proprio", "command"), cfg.envs_per_policy * len(policies), 1))
    env.course_plan = plan = CoursePlan.for_env(env, cfg.envs_per_policy)
    reseed(env, cfg.seed)
    plan.restart()
    return success_rates(policies, env, cfg.episodes)


def test_table3_layout_groups_and_bold():
    cells = [Cell(p, t, r, 10) for p, t, r in [
        ("pi_w", "rubble", 0.50), ("pi_f", "rubble", 0.498), ("pi_w", "walk", 0.9), ("pi_f", "walk", 0.2),
        ("pi_w", "gap_climb", 0.1), ("pi_w", "my_terrain", 0.3), ("pi_w", "climb", 0.4), ("pi_f", "climb", 0.3)]]
    m = SuccessMatrix(cells)
    # rows in the paper's groups (experts' terrains, then the combined ones, then the unseen), unknown ones last
    assert m.groups == [["walk", "climb"], ["rubble"], ["gap_climb"], ["my_terrain"]]
    assert m.policies == ["pi_w", "pi_f"]
    assert m.bold("pi_w", "rubble") and m.bold("pi_f", "rubble")  # 49.8 is within 0.5 points of 50.0
    assert m.bold("pi_w", "walk") and not m.bold("pi_f", "walk")
    md = m.to_markdown().splitlines()
    assert md[0] == "| Terrain | pi_w | pi_f |"
    assert md[2] == "| `walk` | **90.0 (60–98)** | 20.0 (6–51) |"  # with 95 % Wilson intervals of 10 roll-outs
    assert md[4].replace(" ", "") == "||||"  # group separator before rubble
    assert "| `gap_climb` | **10.0 (2–40)** | – |" in md
    assert m.to_csv().splitlines()[1] == "walk,90.0,20.0"
    assert SuccessMatrix.from_json(m.to_json()).rate("pi_f", "rubble") == pytest.approx(49.8)


def test_config_refuses_bad_input():
    with pytest.raises(ValueError, match="twice"):
        EvaluateConfig(terrains=["walk", "walk"])
    with pytest.raises(ValueError, match="fixed by the evaluate stage"):
        EvaluateConfig(terrains=["walk"], env={"num_rows": 3})
    with pytest.raises(ValueError, match="fixed by the evaluate stage"):
        EvaluateConfig(terrains=["walk"], env={"rewards": {"weights": {"torque": -1.0}}})
    with pytest.raises(ValueError):
        EvaluateConfig(terrains=["walk"], difficulty=1.5)
    with pytest.raises(ValueError, match="num_cols\n  the evaluate stage sets it from `tiles`"):
        EvaluateConfig(terrains=["walk"], env={"num_cols": 2})
    cfg = EvaluateConfig(terrains=["walk"], difficulty=0.7).env_config("walk", ("proprio",))
    # 1000 roll-outs: 100 tiles on a 10 x 10 grid, all at the difficulty; fewer roll-outs, as many tiles
    assert (cfg.num_rows, cfg.num_cols) == (10, 10) and cfg.difficulty_range == (0.7, 0.7) and not cfg.curriculum
    two = EvaluateConfig(terrains=["walk"], tiles=2).env_config("walk", ())
    assert (two.num_rows, two.num_cols) == (1, 2)
    assert EvaluateConfig(terrains=["walk"], episodes=20).num_tiles == 20
    assert set(cfg.rewards.weights.values()) == {0.0}  # S_L only: no reward term is computed
    # envs per policy never exceed the roll-outs; policies that do not fit in max_envs take turns
    small = EvaluateConfig(terrains=["walk"], episodes=8, num_envs=64, max_envs=20)
    assert small.envs_per_policy == 8 and small.policies_per_env == 2
    assert small.env_config("walk", ("proprio",), num_envs=16, nthread=1).num_envs == 16
    # a terrain judged at the top of its own (laptop-scale) range
    own = EvaluateConfig(terrains=["walk", "climb"], difficulty=0.9, terrain_difficulty={"climb": 0.3})
    assert own.env_config("climb", ()).difficulty_range == (0.3, 0.3)
    assert own.env_config("walk", ()).difficulty_range == (0.9, 0.9)
    with pytest.raises(ValueError, match="terrain_difficulty"):
        EvaluateConfig(terrains=["walk"], terrain_difficulty={"walk": 1.3})
    with pytest.raises(ValueError, match="fixed by the evaluate stage"):
        EvaluateConfig(terrains=["walk"], env={"difficulty_ranges": {"walk": (0.0, 0.5)}})


def test_evaluate_stage_writes_matrix(expert_dir, tmp_path):
    from stages.evaluate.stage import EvaluateStage

    inp = InputArtifact("expert_walk", 3, "expert", expert_dir, ("walk",))
    cfg = EvaluateConfig(terrains=["walk"], episodes=4, num_envs=4, terrain_difficulty={"walk": 0.2})
    out = EvaluateStage(cfg).run(WorkerContext(tmp_path / "wd", {"policies": [inp]}, 1))
    assert out.kind == "evaluation"
    assert sorted(p.name for p in out.path.iterdir()) == ["config.json", "matrix.csv", "matrix.json", "matrix.md"]
    rate = out.metrics["success/expert_walk/walk"]
    assert 0.0 <= rate <= 1.0
    assert out.metadata["parents"] == ["expert_walk@v3"]
    assert out.metadata["per_policy"] == {"expert_walk@v3": {"walk": rate}}
    assert out.metadata["policy_metrics"] == {"expert_walk@v3": {"eval_success_walk": rate}}  # the engine attaches
    rows = json.loads((out.path / "matrix.json").read_text())
    lo, hi = rows[0].pop("ci_low"), rows[0].pop("ci_high")
    assert rows == [{"policy": "expert_walk", "terrain": "walk", "success_rate": rate, "episodes": 4,
                     "distinct_courses": 4}]
    assert 0.0 <= lo <= rate <= hi <= 1.0 and hi - lo > 0.3  # 4 roll-outs: a wide interval
    assert (out.path / "matrix.md").read_text().splitlines()[0] == "| Terrain | expert_walk |"
    assert "Difficulty 0.9 (`walk` 0.2), 4 roll-outs a cell, each on a course of its own from 4 random tiles" in (
        out.path / "matrix.md").read_text()
    assert [json.loads(line)["difficulty"] for line in (tmp_path / "wd" / CELLS_FILE).read_text().splitlines()] == [0.2]

    # `parkour report` over a directory of artifacts: the matrix and the expert's curves
    from orchestrator.cli import app

    (tmp_path / "arts").mkdir()
    for name, src in (("evaluate", out.path), ("expert_walk", expert_dir)):
        (tmp_path / "arts" / name).symlink_to(src)
    res = CliRunner().invoke(app, ["report", str(tmp_path / "arts"), "--out", str(tmp_path / "report"),
                                   "--no-media"])
    assert res.exit_code == 0, res.output
    assert res.stdout.startswith("Success rate (%): evaluate, ") and "| `walk`" not in res.stdout  # a table
    md = (tmp_path / "report" / "report.md").read_text()
    assert "| `walk` |" in md and "curves_expert_walk.png" in md
    assert (tmp_path / "report" / "curves_expert_walk.png").stat().st_size > 1000
    assert "<table" in (tmp_path / "report" / "report.html").read_text()


def test_cli_evaluate_json(expert_dir):
    from orchestrator.cli import app

    res = CliRunner().invoke(app, ["evaluate", str(expert_dir), "--terrain", "walk", "--episodes", "2",
                                   "--num-envs", "2", "--difficulty", "0.5", "--json"])
    assert res.exit_code == 0, res.output
    rows = json.loads(res.stdout)
    assert len(rows) == 1 and set(rows[0]) == {"policy", "terrain", "success_rate", "episodes", "distinct_courses",
                                               "ci_low", "ci_high"}
    assert rows[0]["terrain"] == "walk" and rows[0]["episodes"] == 2


def test_cli_evaluate_defaults_to_the_policies_training_terminations_and_legs(expert_dir, tmp_path):
    import shutil

    from stages.policy import trained_env

    lax = tmp_path / "lax"
    shutil.copytree(expert_dir, lax)
    cfg = json.loads((lax / "config.json").read_text())
    cfg["stage"]["env"].update(joint_velocity_termination=False, termination_tilt_deg=70.0, leg_capsules=False)
    (lax / "config.json").write_text(json.dumps(cfg))
    inp = [lax, expert_dir]
    got = trained_env(inp[:1])
    assert got["joint_velocity_termination"] is False and got["termination_tilt_deg"] == 70.0
    assert got["leg_capsules"] is False  # its legs' collision model too
    assert got["pd_stiffness"] == 80.0  # the actuation the tiny expert recorded
    assert "joint_velocity_termination" not in trained_env(inp)  # they disagree: Table 2's default stays
    assert "camera_pitch_deg" not in got  # an expert reads no depth: its cameras are not its sensor


def test_sampled_actions_come_from_the_policys_gaussian_and_its_seed(expert_dir):
    from sim.env import ParkourEnv
    from stages.policy import read_policy

    art = read_policy(expert_dir)
    env = ParkourEnv(EvaluateConfig(terrains=["walk"], episodes=64, num_envs=64).env_config("walk",
                                                                                          art.env_obs_groups()))
    obs = env.get_observations()
    mean = art.build(obs)(obs)
    draws = [art.build(obs, sample_seed=s)(obs) for s in (1, 1, 2)]
    assert torch.equal(draws[0], draws[1]) and not torch.equal(draws[0], draws[2])
    std = art.build(obs).model.distribution.std_param.detach()
    z = ((draws[0] - mean) / std).detach()  # standard normal, one draw per env and joint
    assert abs(float(z.mean())) < 0.15 and abs(float(z.std()) - 1.0) < 0.1

    from orchestrator.cli import app

    res = CliRunner().invoke(app, ["evaluate", str(expert_dir), "--terrain", "walk", "--episodes", "2",
                                   "--num-envs", "2", "--sampled", "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)[0]["episodes"] == 2


def test_cli_evaluate_bad_ref(tmp_path):
    from orchestrator.cli import app

    res = CliRunner().invoke(app, ["evaluate", str(tmp_path), "--terrain", "walk"])
    assert res.exit_code == 2 and "no policy.pt" in res.output


def test_policies_side_by_side_act_on_their_own_slices(stand_here):
    cfg = EvaluateConfig(terrains=[stand_here], difficulty=0.0, episodes=8, num_envs=4)
    alone = {v: _run_slices(cfg, stand_here, [Constant(v)])[0] for v in (0.0, 3.0)}
    assert alone[0.0].success_rate == 1.0 and alone[3.0].success_rate == 0.0  # the test can tell them apart
    stand, flail = Constant(0.0), Constant(3.0)
    together = _run_slices(cfg, stand_here, [stand, flail])
    assert together == [alone[0.0], alone[3.0]]  # rates, episodes counted, steps to quota
    assert [r.success_rate for r in _run_slices(cfg, stand_here, [Constant(3.0), Constant(0.0)])] == [0.0, 1.0]
    # each policy sees its own 4 envs; the flailer's slice ends within steps and stops being asked for actions
    assert set(stand.batches) == {4} and set(flail.batches) == {4}
    assert len(flail.batches) == alone[3.0].steps < 10 < len(stand.batches)
    # recurrent resets: each policy gets the done mask of its own slice only
    assert all(d.shape == (4,) for d in stand.resets + flail.resets)
    assert flail.resets[len(flail.batches)].all() and not torch.stack(stand.resets[1:len(flail.batches) + 1]).any()


def test_reseed_in_place_repeats_every_draw(stand_here):
    """The sensors hold the env's Generator: reseeding it in place gives the next turn the same noise and resets."""
    from stages.rollout import success_rates
    from stages.evaluate.runner import make_env, reseed

    cfg = EvaluateConfig(terrains=[stand_here], episodes=4, num_envs=4)
    env = make_env(cfg.env_config(stand_here, ("proprio", "command", "elevation_fine"), 4, 1))
    reseed(env, 0)
    first = env.get_observations().clone()
    success_rates([Constant(0.2)], env, 4, max_steps=30)
    reseed(env, 0)
    again = env.get_observations()
    assert all(torch.equal(first[g], again[g]) for g in ("proprio", "command", "elevation_fine"))
    reseed(env, 1)
    assert not torch.equal(first["proprio"], env.get_observations()["proprio"])  # noise is drawn, not constant


def test_cell_store_keeps_whole_lines_and_drops_a_torn_tail(tmp_path):
    store = CellStore(tmp_path / CELLS_FILE)
    a = CellRecord("pi@v1", "walk", 0.3, 8, 0.25, 8, 2, 8)
    store.add(a)
    with open(tmp_path / CELLS_FILE, "a") as f:
        f.write('{"policy": "pi@v1", "terrain": "cli')  # killed mid-write
    again = CellStore(tmp_path / CELLS_FILE)
    assert again.get("pi@v1", "walk", 0.3, 8) == a and len(again.cells) == 1
    assert again.get("pi@v1", "walk", 0.3, 16) is None and again.get("pi@v2", "walk", 0.3, 8) is None
    b = CellRecord("pi@v1", "climb", 0.3, 8, 0.5, 8, 4, 8)
    again.add(b)
    assert CellStore(tmp_path / CELLS_FILE).cells == {a.key: a, b.key: b}


def test_resume_skips_finished_cells_and_students_share_an_env(expert_dir, tmp_path, monkeypatch):
    import shutil

    from stages.evaluate import runner
    from stages.evaluate.stage import EvaluateStage

    student_dir = tiny_student(tmp_path, expert_dir)
    builds: list[tuple[str, tuple[str, ...], int]] = []
    real = runner.make_env

    def counting(env_cfg):
        builds.append((next(iter(env_cfg.terrains)), env_cfg.obs_groups, env_cfg.num_envs))
        return real(env_cfg)

    monkeypatch.setattr(runner, "make_env", counting)
    policies = [InputArtifact("pi_a", 1, "expert", expert_dir), InputArtifact("pi_s", 1, "foundation", student_dir),
                InputArtifact("pi_b", 2, "expert", expert_dir)]
    cfg = EvaluateConfig(terrains=["walk", "climb"], episodes=2, num_envs=2)
    wd = tmp_path / "wd"
    out = EvaluateStage(cfg).run(WorkerContext(wd, {"policies": policies}, 1))
    expert_obs, student_obs = ("proprio", "command", "elevation_fine"), ("proprio", "command", "depth")
    assert sorted(builds) == sorted([(t, g, n) for t in ("climb", "walk")
                                     for g, n in ((expert_obs, 4), (student_obs, 2))])  # one env per terrain and set
    rows = json.loads((out.path / "matrix.json").read_text())
    assert [(r["policy"], r["terrain"]) for r in rows] == [(p, t) for p in ("pi_a", "pi_s", "pi_b")
                                                            for t in ("walk", "climb")]
    assert (out.path / "matrix.md").read_text().splitlines()[0] == "| Terrain | pi_a | pi_s | pi_b |"
    assert len((wd / CELLS_FILE).read_text().splitlines()) == 6

    # rerun after the output is lost: every cell comes from the cells file, no env is built or stepped
    builds.clear()
    shutil.rmtree(out.path)
    again = EvaluateStage(cfg).run(WorkerContext(wd, {"policies": policies}, 1))
    assert builds == [] and again.metrics == out.metrics and again.metadata == out.metadata

    # a crash after some cells: only the missing ones run, in an env sized for them
    lines = [ln for ln in (wd / CELLS_FILE).read_text().splitlines()
             if json.loads(ln)["terrain"] == "walk" or json.loads(ln)["policy"] == "pi_a@v1"]
    (wd / CELLS_FILE).write_text("\n".join(lines) + "\n" + lines[0][:20])  # plus a line torn by the kill
    builds.clear()
    resumed = EvaluateStage(cfg).run(WorkerContext(wd, {"policies": policies}, 1))
    assert sorted(builds) == sorted([("climb", expert_obs, 2), ("climb", student_obs, 2)])
    assert resumed.metrics == out.metrics


class ConstantArtifact:
    """What the runner needs of a policy artifact, for a constant-action policy."""

    obs_groups = ["proprio", "command"]

    def __init__(self, value: float):
        self.value = value

    def build(self, obs, what: str = "", actuation=None, sample_seed=None, device="cpu") -> Constant:
        return Constant(self.value)


def test_policies_beyond_max_envs_take_turns_on_one_env(stand_here, tmp_path, monkeypatch):
    from stages.evaluate import runner

    sizes: list[int] = []
    real = runner.make_env
    monkeypatch.setattr(runner, "make_env", lambda c: sizes.append(c.num_envs) or real(c))
    policies = [runner.EvalPolicy(f"p{i}@v1", f"p{i}", ConstantArtifact(v)) for i, v in enumerate((0.0, 3.0, 3.0, 0.0))]
    seen = []
    for max_envs, turn_sizes in ((8, [8]), (4, [4]), (64, [16])):
        cfg = EvaluateConfig(terrains=[stand_here], difficulty=0.0, episodes=4, num_envs=4, max_envs=max_envs,
                             workers=1)
        sizes.clear()
        cells = runner.evaluate_matrix(cfg, policies, CellStore(tmp_path / f"cells_{max_envs}.jsonl"),
                                       progress=lambda done, total, fields: seen.append((done, total)))
        assert sizes == turn_sizes  # turns of 2, of 1, all at once: one env each time, reseeded between turns
        assert [cells[(p.ref, stand_here)].success_rate for p in policies] == [1.0, 0.0, 0.0, 1.0]
    assert seen == [(2, 4), (4, 4), (1, 4), (2, 4), (3, 4), (4, 4), (4, 4)]  # cells done / total after each turn


class Recorder(Constant):
    """A constant policy that also keeps every observation it is given."""

    def __call__(self, obs) -> torch.Tensor:
        self.seen = getattr(self, "seen", []) + [obs["proprio"].clone()]
        return super().__call__(obs)


class RecorderArtifact(ConstantArtifact):
    def build(self, obs, what: str = "", actuation=None, sample_seed=None, device="cpu") -> Recorder:
        self.policy = Recorder(self.value)
        return self.policy


def test_one_policy_per_turn_makes_a_cell_independent_of_its_neighbours(stand_here, tmp_path):
    """max_envs = num_envs: a policy sees the same observations (noise, resets) alone or after another policy;
    sharing one env in slices, it does not (the other's resets draw from the same generator)."""
    from stages.evaluate import runner

    def stream(max_envs: int, with_flailer: bool) -> list[torch.Tensor]:
        me = runner.EvalPolicy("me@v1", "me", RecorderArtifact(0.0))
        others = [runner.EvalPolicy("flail@v1", "flail", ConstantArtifact(3.0))] if with_flailer else []
        cfg = EvaluateConfig(terrains=[stand_here], difficulty=0.0, episodes=4, num_envs=4, max_envs=max_envs,
                             workers=1)
        runner.evaluate_matrix(cfg, others + [me], CellStore(tmp_path / f"c_{max_envs}_{with_flailer}.jsonl"))
        return me.artifact.policy.seen

    alone = stream(4, False)
    assert all(torch.equal(a, b) for a, b in zip(alone, stream(4, True), strict=True))
    shared = stream(64, True)
    assert len(shared) == len(alone) and not all(torch.equal(a, b) for a, b in zip(alone, shared))
