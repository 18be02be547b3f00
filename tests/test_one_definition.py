"""One definition per concept: each test fails if a second copy appears or the users stop reading the one."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

ROOT = Path(__file__).resolve().parent.parent
CODE = [p for pkg in ("sim", "terrains", "stages", "registry", "orchestrator") for p in (ROOT / pkg).rglob("*.py")]


def _defining(pattern: str) -> list[str]:
    rx = re.compile(pattern, re.M)
    return sorted(str(p.relative_to(ROOT)) for p in CODE if rx.search(p.read_text()))


def test_depth_demo_renders_the_mounts_training_renders(tmp_path, monkeypatch):
    from orchestrator.cli import app
    from sim.config import EnvConfig
    from sim.env import ParkourEnv
    from sim.layout import STUDENT_OBS
    from sim.robot import anymal_d
    from sim.sensors import depth

    built = []
    real_init = depth.DepthCameras.__init__

    def recording_init(self, *args, **kwargs):
        real_init(self, *args, **kwargs)
        built.append(self.mounts)

    monkeypatch.setattr(depth.DepthCameras, "__init__", recording_init)
    result = CliRunner().invoke(app, ["sim", "depth-demo", "--terrain", "walk", "--out", str(tmp_path / "d.png")])
    assert result.exit_code == 0, result.output
    demo = built[-1]
    env = ParkourEnv(EnvConfig(num_envs=1, num_rows=1, obs_groups=STUDENT_OBS, nthread=1))
    training = env.depth.cameras.mounts
    assert [m.model_dump() for m in demo] == [m.model_dump() for m in training]
    assert tuple(training) == anymal_d().cameras  # both from the robot spec
    # the rear pair is the front pair turned 180 deg about z: (x, y) -> (-x, -y)
    by_name = {m.name: m for m in training}
    for front, rear in (("front_upper", "rear_upper"), ("front_lower", "rear_lower")):
        (fx, fy, fz), (rx, ry, rz) = by_name[front].position, by_name[rear].position
        assert (rx, ry, rz) == (-fx, -fy, fz) and by_name[rear].yaw_deg == by_name[front].yaw_deg + 180.0
    assert _defining(r"^class CameraMount\b") == ["sim/robot.py"]
    assert _defining(r"^(ANYMAL_D_MOUNTS|_CAMERAS|_FRONT_UPPER)\s*[:=]") == ["sim/robot.py"]


def test_quaternion_helpers_are_defined_once_and_batch_any_shape():
    from sim.math import quat_to_mat, yaw_quat

    assert _defining(r"^def (quat_to_mat\w*|yaw_quat)\b") == ["sim/math.py"]
    yaw = np.array([[0.3, -1.2], [2.0, 0.0]])
    rot = quat_to_mat(yaw_quat(yaw))
    assert rot.shape == (2, 2, 3, 3)
    np.testing.assert_allclose(rot[..., 0, 0], np.cos(yaw), atol=1e-12)
    np.testing.assert_allclose(rot[..., 1, 0], np.sin(yaw), atol=1e-12)
    np.testing.assert_allclose(quat_to_mat(yaw_quat(0.5)), quat_to_mat(yaw_quat(np.array([0.5])))[0])


def test_parkour_home_is_resolved_in_one_place(monkeypatch, tmp_path):
    from registry import home as registry_home
    from terrains import catalogue, home

    monkeypatch.chdir(tmp_path)
    for value, expected in (("store", tmp_path / "store"), ("", tmp_path / ".parkour"), (None, tmp_path / ".parkour")):
        if value is None:
            monkeypatch.delenv("PARKOUR_HOME", raising=False)
        else:
            monkeypatch.setenv("PARKOUR_HOME", value)
        assert home.parkour_home() == registry_home.parkour_home() == expected
        assert catalogue.terrains_home() == expected / "terrains"
        assert registry_home.artifact_root() == expected / "artifacts"
    assert _defining(r"environ(\.get\(|\[)\s*[\"']PARKOUR_HOME") == ["terrains/home.py"]


TABLE_2 = {"track_position": 10.0, "track_heading": 5.0, "joint_velocity": -1e-3, "torque": -1e-5,
           "joint_velocity_limit": -1.0, "torque_limit": -0.2, "base_acceleration": -1e-3, "feet_acceleration": -2e-3,
           "action_rate": -1e-2, "feet_force": -1e-5, "dont_wait": -1.0, "stand_at_target": -0.5, "collision": -1.0,
           "termination": -2e3}


def test_a_reward_term_is_one_entry():
    import inspect

    import pytest

    from sim import config, rewards

    assert config.PAPER_REWARDS is rewards.PAPER_REWARDS  # the config reads the entries, no copy of its own
    assert config.RewardConfig().weights == rewards.PAPER_REWARDS
    assert {n: w for n, w in rewards.PAPER_REWARDS.items() if n in TABLE_2} == TABLE_2
    beyond_table_2 = {n for n in rewards.PAPER_REWARDS if n not in TABLE_2}  # exploration terms, a user's own
    assert set(rewards.EXPLORATION) <= beyond_table_2
    assert all(rewards.PAPER_REWARDS[n] == 0.0 for n in beyond_table_2)  # not in Table 2: off by default
    for name, entry in rewards.REGISTRY.items():
        assert rewards.TERMS[name] is entry.func is getattr(rewards, name)
    # every public function of one step's inputs is a registered term
    funcs = [n for n, f in vars(rewards).items() if inspect.isfunction(f) and f.__module__ == rewards.__name__
             and not n.startswith("_") and list(inspect.signature(f).parameters) == ["x"]]
    assert set(funcs) - {"compute"} == set(rewards.REGISTRY)
    with pytest.raises(ValueError, match="defined twice"):
        rewards.term(1.0)(rewards.torque)
    assert _defining(r"[\"']track_position[\"']\s*:\s*10") == []  # no weight table beside the entries


def test_a_reward_parameter_is_one_entry():
    import inspect

    import pytest

    from sim import config, rewards

    fields, own = config.RewardConfig.model_fields, set(config.RewardConfig.__annotations__)  # own: the shaping's
    assert set(fields) == set(rewards.PARAMS) | own and not set(rewards.PARAMS) & own
    source = Path(rewards.__file__).read_text()  # the module imported (the docs test's copy holds its example)
    owner: dict[str, str] = {}
    for name, entry in rewards.REGISTRY.items():
        assert set(entry.uses) <= set(owner), name  # declared by an earlier term, named here
        read = set(re.findall(r"\bx\.cfg\.(\w+)", inspect.getsource(entry.func))) & set(rewards.PARAMS)
        assert read <= set(entry.params) | set(entry.uses), name  # a term reads what it declares or names
        for param, spec in entry.params.items():
            owner[param] = name
            assert len(re.findall(rf"[\"']{param}[\"']\s*:\s*Param\(", source)) == 1, param
            f = fields[param]
            assert (f.annotation, f.default, f.description) == (spec.field_type(), spec.default, spec.description)
            bounds = {k: getattr(m, k) for m in f.metadata for k in ("gt", "ge", "le") if hasattr(m, k)}
            assert bounds == spec.bounds(), param
    assert owner.keys() == rewards.PARAMS.keys()
    assert set(re.findall(r"\bcfg\.(\w+)", source)) <= set(fields)
    assert _defining(r"^\s+(" + "|".join(rewards.PARAMS) + r")\s*:.*=\s*Field\(") == []  # no field by hand

    def probe(x):
        return x

    with pytest.raises(ValueError, match="declared twice"):
        rewards.term(1.0, params={"track_position_slope": rewards.Param(1.0, "again")})(probe)
    with pytest.raises(ValueError, match="undeclared"):
        rewards.term(1.0, uses=("track_position_slop",))(probe)
    assert "probe" not in rewards.REGISTRY


def test_pipeline_defaults_merge_in_one_place():
    assert _defining(r"^def _?merge\b") == ["orchestrator/profiles.py"]  # the loader's defaults and the profiles'


def test_a_stage_kinds_tables_are_declared_on_the_kinds():
    from registry.contract import ARTIFACT_KINDS, POLICY_ARTIFACT_KINDS, STUDENT_KINDS
    from stages.base import BUILT_IN_KINDS, config_class, declared_inputs

    built_in = sorted(BUILT_IN_KINDS)
    outputs = {k: config_class(k).OUTPUT for k in built_in if config_class(k).OUTPUT}
    accepts = {(k, name): spec.accepts for k in built_in for name, spec in declared_inputs(config_class(k)).items()}
    assert outputs == {"expert": "expert", "distill": "foundation", "finetune": "finetuned", "evaluate": "evaluation",
                       "hierarchical": "hierarchical", "vae": "vae", **({"record": "dataset"} if "record" in outputs
                                                                         else {})}
    assert {key: v for key, v in accepts.items() if key[0] != "record"} == {
        ("expert", "init_from"): ("expert",), ("distill", "experts"): ("expert",), ("distill", "start"): STUDENT_KINDS,
        ("finetune", "start"): STUDENT_KINDS, ("evaluate", "policies"): POLICY_ARTIFACT_KINDS,
        ("hierarchical", "experts"): ("expert",), ("vae", "experts"): ("expert",),
        **{key: v for key, v in accepts.items() if key[0] == "distill" and key[1] not in ("experts", "start")}}
    assert _defining(r"^(STAGE_OUTPUTS|INPUT_KINDS)\s*=") == []  # no table beside the declarations
    assert _defining(r"^STUDENT_KINDS\s*=") == ["registry/contract.py"]
    # registry/ stores artifact kinds and names no stage kind (the orchestrator passes the kinds' tables down)
    stage_only = sorted(set(BUILT_IN_KINDS) - set(ARTIFACT_KINDS))
    named = _defining(r"[\"'](" + "|".join(stage_only) + r")[\"']")
    assert [f for f in named if f.startswith("registry/")] == []


def test_the_env_settings_are_defined_once():
    from sim.config import EnvConfig
    from stages.base import BUILT_IN_KINDS, config_class
    from stages.settings import STAGE_OWNED, EnvOverrides, _Overrides

    # one partial EnvConfig, made from EnvConfig's fields: same names (less the stage's own), types and defaults
    assert set(EnvOverrides.model_fields) == set(EnvConfig.model_fields) - set(STAGE_OWNED)
    for name, f in EnvOverrides.model_fields.items():
        assert f.annotation == EnvConfig.model_fields[name].annotation, name
        assert f.get_default(call_default_factory=True) == EnvConfig.model_fields[name].get_default(
            call_default_factory=True), name
    simulating = [k for k in sorted(BUILT_IN_KINDS) if "env" in config_class(k).model_fields]
    assert len(simulating) >= 6
    for kind in simulating:
        assert issubclass(config_class(kind).model_fields["env"].annotation, _Overrides), kind
    assert _defining(r"^\s+env: dict\[") == []  # no untyped `env:` left in a stage config
    assert _defining(r"^(class EnvOverrides\b|EnvOverrides = )") == ["stages/settings.py"]
    assert _defining(r"^def _(difficulty|ranges|known_groups)\b") == ["sim/config.py"]  # the env checks, once
    # the physics backend's default is EnvConfig's, read by whoever needs it
    assert _defining(r"^\s+backend: .*= (Field\()?[\"']batch[\"']") == ["sim/config.py"]
    assert _defining(r"[\"']backend[\"'],\s*[\"']batch[\"']|[\"']backend[\"']:\s*[\"']batch[\"']") == []
    assert EnvOverrides().backend == "batch" and EnvOverrides().device == "cpu"
