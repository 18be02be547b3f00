"""`parkour evaluate REF… --terrain T…` and `parkour report PIPELINE --out DIR` (typer only at import time)."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Optional

import typer

from orchestrator.clitools import fail, print_json


def _input(ref: str):
    """A registry reference (name@v3, name@alias, bare name) or a plain artifact directory."""
    from stages.base import InputArtifact

    path = Path(ref)
    if path.is_dir():
        if not (path / "policy.pt").is_file():
            fail(f"{ref}: directory holds no policy.pt; not a policy artifact")
        return InputArtifact(name=path.name, version=0, kind="policy", path=path)
    from orchestrator.worker import input_artifact
    from registry import Registry, RegistryError
    from registry.contract import POLICY_ARTIFACT_KINDS

    try:
        registry = Registry()
        rec = registry.verified(registry.resolve(ref))  # missing or damaged: one line naming it
    except (RegistryError, ValueError) as e:
        fail(str(e))
    if rec.kind not in POLICY_ARTIFACT_KINDS:
        fail(f"{rec.ref} is an artifact of kind {rec.kind}, not a policy ({', '.join(POLICY_ARTIFACT_KINDS)})")
    return input_artifact(rec)


def _echo_context(workdir: Path, inputs: dict, threads: int, what: str):
    """A worker context that also says on stderr how far the evaluation is (cells done / total, roll-outs per s)."""
    from orchestrator.context import WorkerContext

    class EchoContext(WorkerContext):
        def progress(self, step: int, total: int, **fields: float) -> None:
            super().progress(step, total, **fields)
            rate = fields.get("episodes_per_s")
            typer.echo(f"{what}: {step}/{total} cells" + (f", {rate:.1f} roll-outs/s" if rate else ""), err=True)

    return EchoContext(workdir, inputs, threads)


def _overrides(items: list[str]) -> dict:
    import yaml

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            fail(f"--env {item!r}: expected KEY=VALUE (e.g. joint_velocity_termination=false)")
        out[key] = yaml.safe_load(value)
    return out


def evaluate_cmd(refs: list[str] = typer.Argument(..., help="Policies: name@v3, name@alias, a bare name or a dir."),
                 terrain: list[str] = typer.Option(..., "--terrain", help="Terrain to evaluate on (repeat)."),
                 difficulty: float = typer.Option(0.9, "--difficulty", help="Fixed difficulty in [0, 1]."),
                 episodes: int = typer.Option(1000, "--episodes", help="Roll-outs per policy and terrain."),
                 num_envs: int = typer.Option(64, "--num-envs", help="Envs per policy (policies that read the same "
                                              "observations share one simulation)."),
                 tiles: Optional[int] = typer.Option(None, "--tiles", min=1, help="Random tiles of each terrain "
                                                     "the roll-outs' courses come from (default: min(episodes, "
                                                     "100))."),
                 seed: int = typer.Option(0, "--seed"),
                 env: list[str] = typer.Option([], "--env", help="EnvConfig override KEY=VALUE (repeat), e.g. "
                                               "joint_velocity_termination=false; PD gains and terminations default to "
                                               "the policies' (their training config)."),
                 sampled: bool = typer.Option(False, "--sampled", help="Draw actions from the policies' Gaussians "
                                              "(seeded) instead of taking the mean."),
                 alone: bool = typer.Option(False, "--alone", help="Each policy in a turn of its own on the same "
                                            "envs and seed, so its rates do not depend on the policies beside it "
                                            "(slower: no shared simulation steps)."),
                 as_json: bool = typer.Option(False, "--json", help="One object per policy and terrain.")) -> None:
    """Success rate of each policy on each terrain (not registered; use a pipeline's evaluate stage for that)."""
    from pydantic import ValidationError

    from stages.evaluate.config import EvaluateConfig
    from stages.policy import trained_env
    from stages.evaluate.stage import EvaluateStage
    from stages.evaluate.table import SuccessMatrix

    inputs = [_input(r) for r in refs]
    try:
        cfg = EvaluateConfig(terrains=list(terrain), difficulty=difficulty, episodes=episodes, num_envs=num_envs,
                             tiles=tiles, seed=seed, env={**trained_env([i.path for i in inputs]), **_overrides(env)},
                             actions="sampled" if sampled else "mean")
    except ValidationError as e:
        err = e.errors()[0]
        fail(f"evaluate: {'.'.join(map(str, err['loc'])) or 'config'}: {err['msg']}")
    if alone:  # one policy's slice per simulation: each policy takes a turn of its own
        cfg = cfg.model_copy(update={"max_envs": cfg.envs_per_policy})
    with tempfile.TemporaryDirectory(prefix="parkour-eval-") as wd:
        ctx = _echo_context(Path(wd), {"policies": inputs}, 1, "evaluate")
        try:
            out = EvaluateStage(cfg).run(ctx)
        except (ValueError, KeyError, FileNotFoundError) as e:
            fail(f"evaluate: {e}", 1)
        matrix = SuccessMatrix.from_json((out.path / "matrix.json").read_text())
    if as_json:
        print_json([c.to_dict() for c in matrix.cells.values()])
    else:
        from orchestrator.cli.matrix_view import print_matrix

        print_matrix(matrix)


def report_cmd(pipeline: str = typer.Argument(..., help="Pipeline YAML, pipeline name, or a directory of artifacts."),
               out: Path = typer.Option(..., "--out", help="Directory for report.md, report.html and pictures."),
               media: bool = typer.Option(True, "--media/--no-media", help="Watch one episode of each policy "
                                          "(video or contact sheet, a student's depth view).")) -> None:
    """The pipeline's success matrices (heat-map with intervals), lineage, training curves and one episode of each
    policy: report.md and one self-contained report.html."""
    from orchestrator.report.build import artifacts_in_dir, write_report

    src = Path(pipeline)
    compare = None
    if src.is_dir():
        artifacts = artifacts_in_dir(src)
        title = src.name
    else:
        artifacts, title, compare = _pipeline_artifacts(pipeline)
    if not artifacts:
        fail(f"{pipeline}: no registered artifacts found (run the pipeline first)")
    written = write_report(artifacts, out, title, media=media, say=lambda t: typer.echo(f"report: {t}", err=True),
                           compare=compare)
    from orchestrator.cli.matrix_view import print_matrix
    from orchestrator.report.build import artifacts_by_ref, load_matrix

    by_ref = artifacts_by_ref(artifacts)
    for art in artifacts:  # the success table on the terminal too (what `make demo` shows)
        if art.kind == "evaluation" and (art.path / "matrix.json").is_file():
            view = load_matrix(art, by_ref)
            print_matrix(view.matrix, f"Success rate (%): {art.name}, {view.episodes} roll-outs a cell; difficulty "
                                      f"{view.difficulty}")
            for note in view.notes:
                typer.echo(note)
    typer.echo(f"report: {written} and {written.with_suffix('.html')}")


def _pipeline_artifacts(pipeline: str) -> tuple[list, str, object]:
    """The newest version of each artifact the pipeline registered (`report.ReportArtifact`s), its name, and its
    `report.compare` with the arms' artifacts (`orchestrator.report.compare.Comparison`; None without one, or for a name)."""
    from registry import Registry, RegistryError
    from orchestrator.report.build import from_record
    from orchestrator.report.compare import Comparison

    name = pipeline
    if Path(pipeline).is_file():  # each stage's artifact by content key; a stage without one is named, not dropped
        from orchestrator.clitools import load_or_fail
        from orchestrator.plan import plan

        loaded, registry = load_or_fail(Path(pipeline)), Registry()
        found, by_stage = [], {}
        for row in plan(loaded, registry):
            if row.status == "cached":
                found.append(by_stage.setdefault(row.id, from_record(registry.resolve(row.artifact))))
                continue
            # its config or code changed since it ran: report the newest version there is, and say so
            try:
                newest = registry.resolve(loaded.stages[row.id].artifact_name)  # a bare name: its latest version
            except RegistryError:
                newest = None
            if newest is None:
                typer.echo(f"report: stage {row.id} has no artifact ({row.status}: {row.reason})", err=True)
                continue
            typer.echo(f"report: stage {row.id}: {newest.ref} is not current ({row.status}: {row.reason}); "
                       "reporting it anyway", err=True)
            found.append(by_stage.setdefault(row.id, from_record(newest)))
        spec = loaded.spec.report.compare if loaded.spec else None
        compare = spec and Comparison(
            {m: {s: (by_stage[sid].name, by_stage[sid].path) for s, sid in arms.items() if sid in by_stage}
             for m, arms in spec.methods.items()}, dict(spec.terrain_sets), spec.smooth)
        return found, loaded.name, compare
    newest = {}
    for rec in Registry().list():
        if rec.pipeline == name and (rec.name not in newest or rec.version > newest[rec.name].version):
            newest[rec.name] = rec
    return [from_record(r) for r in sorted(newest.values(), key=lambda r: r.created)], name, None


def video_cmd(ref: str = typer.Argument(..., help="Policy: name@v3, name@alias, a bare name or a dir."),
              terrain: str = typer.Option(..., "--terrain"),
              difficulty: float = typer.Option(0.9, "--difficulty", min=0.0, max=1.0),
              out: Path = typer.Option(..., "--out", help=".mp4: the video; .png or .jpg: a contact sheet of "
                                       "--frames frames."),
              env_index: int = typer.Option(0, "--env-index", help="Which env's robot to follow."),
              num_envs: int = typer.Option(4, "--num-envs", min=1),
              tiles: int = typer.Option(4, "--tiles", min=1),
              seed: int = typer.Option(0, "--seed"),
              view: str = typer.Option("three-quarter", "--view", help="side, behind or three-quarter."),
              frames: int = typer.Option(12, "--frames", min=1, help="Frames in a contact sheet."),
              width: int = typer.Option(480, "--width", min=16),
              height: int = typer.Option(360, "--height", min=16),
              max_seconds: float = typer.Option(30.0, "--max-seconds", min=0.1),
              env: list[str] = typer.Option([], "--env", help="EnvConfig override KEY=VALUE (repeat).")) -> None:
    """Render one env's first episode (the evaluation's env: what a success-rate cell counts) with MuJoCo's
    renderer; headless machines use EGL unless MUJOCO_GL says otherwise."""
    import os

    from sim.render import VIEWS  # sim/__init__ sets MUJOCO_GL before anything imports mujoco

    if out.suffix not in (".mp4", ".png", ".jpg"):
        fail(f"--out {out}: expected a .mp4 (video), .png or .jpg (contact sheet) file")
    if view not in VIEWS:
        fail(f"--view {view!r}: expected one of {', '.join(VIEWS)}")
    import cv2
    import numpy as np

    from sim.render import contact_sheet, write_video
    from stages.evaluate.video import record

    policy = _input(ref)
    label = f"{policy.name}@v{policy.version}" if policy.version else ""  # a plain directory: the policy's own name
    try:
        rec = record(policy.path, terrain, difficulty, name=label, env_overrides=_overrides(env), env_index=env_index,
                     num_envs=num_envs, tiles=tiles, seed=seed, max_seconds=max_seconds, size=(width, height),
                     view=VIEWS[view], say=lambda text: typer.echo(f"video: {text}", err=True))
    except (ValueError, KeyError, FileNotFoundError, RuntimeError) as e:
        fail(f"video: {e}", 1)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.partial{out.suffix}")  # nothing half-written under the real name
    try:
        if out.suffix == ".mp4":
            typer.echo(f"video: encoding {len(rec.frames)} frames as H.264", err=True)
            write_video(rec.frames, str(tmp), rec.fps)
        else:
            picks = np.unique(np.linspace(0, len(rec.frames) - 1, frames).round().astype(int))
            cv2.imwrite(str(tmp), contact_sheet([rec.frames[k] for k in picks], min(4, len(picks)))[:, :, ::-1])
        os.replace(tmp, out)
    except (OSError, RuntimeError) as e:
        tmp.unlink(missing_ok=True)
        fail(f"video: {e}", 1)
    typer.echo(f"{out}: {rec.outcome} after {rec.seconds:.1f} s, {rec.distance:.2f} m from the target "
               f"({len(rec.frames)} frames)")


def results_cmd(spec: Path = typer.Option(Path("checkpoints/matrix.yaml"), "--spec", help="Which checkpoints, "
                                           "terrains, protocols and roll-outs (checkpoints/matrix.yaml)."),
                into: Path = typer.Option(Path("docs/results.md"), "--into", help="Page whose generated parts are "
                                          "replaced (between each protocol's `generated by make results` markers)."),
                protocol: Optional[list[str]] = typer.Option(None, "--protocol", help="Only this protocol's matrix "
                                                             "(repeatable; default: every one of the spec)."),
                episodes: Optional[int] = typer.Option(None, "--episodes", min=1, help="Roll-outs a cell instead of "
                                                       "the spec's."),
                threads: int = typer.Option(2, "--threads", min=1, help="CPU threads for the simulation.")) -> None:
    """The current success matrices of the committed checkpoints in Table 3's layout, one per protocol of the spec,
    every cell with its interval, written into the results page with the command, date and machine. Finished cells
    are kept under $PARKOUR_HOME/results, so an interrupted run resumes."""
    from orchestrator.report.results import evaluate_config, load_spec

    try:
        s = load_spec(spec, episodes)
        if unknown := sorted(set(protocol or ()) - set(s.protocols)):
            raise ValueError(f"--protocol {unknown}: {spec} has {sorted(s.protocols)}")
        chosen = [s.protocols[p] for p in (protocol or s.protocols)]
        configs = [evaluate_config(s, p) for p in chosen]
    except ValueError as e:
        fail(str(e))
    for p, cfg in zip(chosen, configs):
        _one_matrix(s, p, cfg, into, threads, episodes, len(chosen) < len(s.protocols))


def _one_matrix(s, protocol, cfg, into: Path, threads: int, episodes: Optional[int], only: bool) -> None:
    import json
    import os
    import time
    from datetime import datetime, timezone

    from registry.home import parkour_home
    from stages.base import InputArtifact
    from orchestrator.report.results import section, workdir_key, write_between_markers
    from stages.evaluate.stage import EvaluateStage
    from stages.evaluate.table import SuccessMatrix

    inputs = [InputArtifact(name=d.name, version=0, kind="policy", path=d) for d in s.dirs]
    wd = parkour_home() / "results" / workdir_key(s, protocol)
    wd.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    out = EvaluateStage(cfg).run(_echo_context(wd, {"policies": inputs}, threads, f"results {protocol.name}"))
    found = SuccessMatrix.from_json((out.path / "matrix.json").read_text())
    matrix = SuccessMatrix(list(found.cells.values()), policies=found.policies, terrains=s.terrains,
                           column_groups=s.groups)
    # the time of every run that worked on this matrix (a resumed run adds to the interrupted one's)
    spent = wd / "seconds.json"
    total = (json.loads(spent.read_text()) if spent.exists() else 0.0) + time.monotonic() - t0
    spent.write_text(json.dumps(total))
    command = "make results" if episodes is None and not only else " ".join(
        ["parkour results", *([f"--protocol {protocol.name}"] if only else []),
         *([f"--episodes {episodes}"] if episodes is not None else [])])
    text = section(s, protocol, matrix, command=command,
                   date=datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), seconds=total, cores=threads,
                   tiles=cfg.num_tiles, load=os.getloadavg()[2])
    write_between_markers(into, text, protocol.markers, heading=f"Current matrix: {protocol.name}")
    typer.echo(matrix.to_markdown(), nl=False)
    typer.echo(f"results {protocol.name}: {into} ({time.monotonic() - t0:.0f} s)")


def register_top_level(root: typer.Typer) -> None:
    root.command("results")(results_cmd)
    root.command("evaluate")(evaluate_cmd)
    root.command("report")(report_cmd)
    root.command("video")(video_cmd)
