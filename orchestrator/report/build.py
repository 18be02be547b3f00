"""`parkour report`: a pipeline's success matrices, its policies' lineage, training curves and one watched episode
per policy, as report.md (with PNG files) and one self-contained report.html.

Artifacts come from the registry (a pipeline's newest version of each) or from a directory of artifact directories:
evaluations hold matrix.json, policies curves.csv (one row per training iteration) and, when packed, lineage.json.
"""

from __future__ import annotations

import json
import platform
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

from stages.artifacts import trained_on
from orchestrator.report.compare import Comparison
from orchestrator.report.html import data_uri, esc, lineage_html, matrix_html, page
from orchestrator.report.media import Episode, plot_curves, watch
from orchestrator.report.seeds import seeds_section
from stages.evaluate.table import SuccessMatrix
from stages.evaluate.trained import read_curves, zero_notes


@dataclass(frozen=True)
class ReportArtifact:
    name: str
    kind: str  # expert | foundation | finetuned | evaluation | policy
    path: Path
    ref: str = ""  # name@vN in the registry
    parents: tuple[str, ...] = ()
    made_by: str = ""  # "distill stage `distill`", "imported from checkpoints/lt_expert_climb", ...
    imported: bool = False
    extra: dict = field(default_factory=dict)


def _lineage_head(d: Path) -> dict:
    try:
        return json.loads((d / "lineage.json").read_text())[0]
    except (OSError, ValueError, IndexError, KeyError):
        return {}


def artifacts_in_dir(root: Path) -> list[ReportArtifact]:
    """Every artifact directory directly under `root` (or `root` itself)."""
    dirs = [root, *sorted(p for p in root.iterdir() if p.is_dir())]
    found = []
    for d in dirs:
        if (d / "matrix.json").is_file():
            found.append(ReportArtifact(d.name, "evaluation", d))
        elif (d / "curves.csv").is_file() or (d / "policy.pt").is_file():
            head = _lineage_head(d)
            made = f"{head['stage_kind']} stage `{head.get('stage_id', '')}` of {head.get('pipeline', '?')}" \
                if head.get("stage_kind") else ""
            found.append(ReportArtifact(d.name, head.get("kind", "policy"), d, head.get("ref", ""),
                                        tuple(head.get("parents", ())), made))
    return found


def from_record(rec) -> ReportArtifact:
    """A registry record (registry.record.ArtifactRecord) as the report sees it."""
    src = rec.metadata.get("imported_from")
    made = (f"imported from {src}" + (f" ({rec.metadata['origin']})" if rec.metadata.get("origin") else "")
            if src else f"{rec.stage_kind} stage `{rec.stage_id}`")
    group = {k: rec.metadata[k] for k in ("group", "seed", "group_seeds") if k in rec.metadata}  # replicates
    return ReportArtifact(rec.name, rec.kind, Path(rec.path), rec.ref, tuple(rec.parents), made, bool(src), group)


@dataclass(frozen=True)
class EvaluationView:
    """An evaluation as the report and the terminal show it: the matrix (columns grouped into imported / trained
    here when it has imported policies), roll-outs a cell, the difficulty per terrain and the zero-success notes."""

    matrix: SuccessMatrix
    episodes: int | str
    difficulty: str  # "walk 0.3, climb 0.1, ..."
    notes: list[str]


def load_matrix(art: ReportArtifact, by_ref: dict[str, ReportArtifact]) -> EvaluationView:
    """`art`'s matrix.json and config.json; `by_ref` (ref -> artifact) gives the policy behind each label."""
    found = SuccessMatrix.from_json((art.path / "matrix.json").read_text())
    try:
        config = json.loads((art.path / "config.json").read_text())
    except (OSError, ValueError):
        config = {}
    stage, label_refs = config.get("stage", {}), config.get("policies", {})
    labels = {label: by_ref[ref] for label, ref in label_refs.items() if ref in by_ref}
    groups = {}
    if any(a.imported for a in labels.values()):
        groups = {label: ("imported" if a.imported else "trained here") for label, a in labels.items()}
    matrix = SuccessMatrix(list(found.cells.values()), found.policies, found.terrains, groups)
    own, base = stage.get("terrain_difficulty", {}), stage.get("difficulty", 0.9)
    notes = zero_notes(matrix, {k: (a.kind, a.path) for k, a in labels.items()}, lambda t: own.get(t, base))
    return EvaluationView(matrix, stage.get("episodes", "?"),
                          ", ".join(f"{t} {own.get(t, base):g}" for t in matrix.terrains), notes)


def artifacts_by_ref(artifacts: list[ReportArtifact]) -> dict[str, ReportArtifact]:
    by_ref = {a.ref: a for a in artifacts if a.ref}
    by_ref.update({f"{a.name}@v0": a for a in artifacts})  # `parkour evaluate` on plain directories
    return by_ref


def _matrix_section(art: ReportArtifact, by_ref: dict[str, ReportArtifact], md: list, body: list) -> None:
    view = load_matrix(art, by_ref)
    caption = (f"{view.episodes} roll-outs a cell (the paper: 1000), each on a course of its own; the deterministic "
               f"policy. Difficulty per terrain: {view.difficulty}. Under each rate its 95 % Wilson interval; hover a "
               "cell for its counts.")
    md += [f"## Success rate (%): `{art.name}`", "", caption, "", view.matrix.to_markdown(),
           *[f"> {n}" for n in view.notes], ""]
    body += [f"<h2>Success rate (%): {esc(art.name)}</h2><p class=note>{esc(caption)}</p>", matrix_html(view.matrix),
             *[f"<p class=warn>{esc(n)}</p>" for n in view.notes]]


def _eval_difficulty(evals: list[ReportArtifact]) -> Callable[[str], float]:
    """The difficulty the (first) evaluation judged a terrain at: where a watched episode is run."""
    for art in evals:
        try:
            stage = json.loads((art.path / "config.json").read_text())["stage"]
        except (OSError, ValueError, KeyError):
            continue
        return lambda t, s=stage: float(s.get("terrain_difficulty", {}).get(t, s.get("difficulty", 0.9)))
    return lambda t: 0.0


def _compare_section(cmp: Comparison, evals: list[ReportArtifact], out: Path, md: list, body: list) -> None:
    from orchestrator.report.compare import draw_figure, tables_html, tables_markdown

    png = out / "comparison.png"
    caption = ("Per start and terrain set, each method's mean training success over its RL iterations (the "
               "curriculum's episodes, sampled actions), shaded from the set's worst to its best terrain; then "
               "each evaluation's mean success per set (mean actions, the matrix's difficulty).")
    md += ["## Comparison of methods", "", caption, ""]
    body += ["<h2>Comparison of methods</h2>", f"<p class=note>{esc(caption)}</p>"]
    if draw_figure(cmp, png):
        md += [f"![comparison of methods]({png.name})", ""]
        body.append(f'<img alt="comparison of methods" src="{data_uri(png)}">')
    found = [(a.name, a.path) for a in evals]
    md += tables_markdown(cmp, found)
    body += tables_html(cmp, found)


def write_report(artifacts: list[ReportArtifact], out: Path, title: str, *, media: bool = True,
                 say: Callable[[str], None] | None = None, compare: Comparison | None = None) -> Path:
    """Write report.md, report.html and its pictures into `out`; return the Markdown file. `compare`: the
    pipeline's comparison of methods (`compare`), drawn after the matrices."""
    say = say or (lambda text: None)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    made = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    from orchestrator.report.results import cpu_model

    subtitle = f"Generated {made} on {platform.node() or 'this machine'} ({cpu_model()})."
    md, body = [f"# Report: {title}", "", subtitle, ""], []
    by_ref = artifacts_by_ref(artifacts)
    evals = [a for a in artifacts if a.kind == "evaluation"]
    policies = [a for a in artifacts if a.kind != "evaluation"]
    for art in evals:
        say(f"matrix of {art.name}")
        _matrix_section(art, by_ref, md, body)
        seeds_section(art, by_ref, out, md, body)  # its replicate groups, if any (seeds.py)
    if compare is not None:
        say("comparison of methods")
        _compare_section(compare, evals, out, md, body)

    _lineage_section(policies, md, body)
    _curves_section(policies, out, md, body)
    if media and policies:
        _episodes_section(policies, _eval_difficulty(evals), out, say, md, body)
    say("writing report.html")
    (out / "report.md").write_text("\n".join(md) + "\n")
    (out / "report.html").write_text(page(f"Report: {title}", body, subtitle))
    return out / "report.md"


def _lineage_section(policies: list[ReportArtifact], md: list[str], body: list[str]) -> None:
    """One row per policy: its kind, the stage that made it, its parents and the terrains it trained on."""
    rows = [{"name": a.name, "kind": a.kind, "made_by": a.made_by, "parents": a.parents,
             "trained_on": ", ".join(f"{t} {lo:g}–{hi:g}" for t, (lo, hi) in trained_on(a.path).items())}
            for a in policies]
    if rows:
        body += ["<h2>Policies and their lineage</h2>", lineage_html(rows)]
        md += ["## Policies", "", "| policy | kind | made by | parents |", "|---|---|---|---|",
               *[f"| {r['name']} | {r['kind']} | {r['made_by']} | {', '.join(r['parents']) or '–'} |" for r in rows],
               ""]


def _curves_section(policies: list[ReportArtifact], out: Path, md: list[str], body: list[str]) -> None:
    """One picture of training curves per policy that has a curves.csv."""
    md += ["## Training curves", ""]
    body.append("<h2>Training curves</h2>")
    for art in policies:
        png = out / f"curves_{art.name}.png"
        if (art.path / "curves.csv").is_file() and plot_curves(f"{art.name} ({art.kind})",
                                                                read_curves(art.path / "curves.csv"), png):
            md += [f"### `{art.name}` ({art.kind})", "", f"![{art.name}]({png.name})", ""]
            body += [f"<h3>{esc(art.name)} ({esc(art.kind)})</h3>", f'<img alt="curves of {esc(art.name)}" '
                     f'src="{data_uri(png)}">']


def _episodes_section(policies: list[ReportArtifact], difficulty: Callable[[str], float], out: Path,
                      say: Callable[[str], None], md: list[str], body: list[str]) -> None:
    """One watched episode of each policy on its first training terrain, at the difficulty the matrix judges it."""
    md += ["## One episode of each policy", ""]
    body.append("<h2>One episode of each policy</h2><p class=note>The evaluation's env on the policy's first "
                "training terrain, at the difficulty the matrix judges it at.</p>")
    for art in policies:
        terrains = list(trained_on(art.path)) or ["walk"]
        d = difficulty(terrains[0])
        say(f"watching {art.name} on {terrains[0]} @ {d:g}")
        try:
            ep = watch(art.path, art.name, terrains[0], d, out, say=lambda t, n=art.name: say(f"{n}: {t}"))
        except (RuntimeError, ValueError, KeyError, FileNotFoundError) as e:
            body.append(f"<p class=warn>{esc(art.name)}: not watched ({esc(e)})</p>")
            continue
        body.append(_episode_html(art.name, ep))
        md += [f"- `{art.name}` on {ep.terrain} @ {ep.difficulty:g}: {ep.outcome} after {ep.seconds:.1f} s "
               f"([contact sheet]({ep.sheet.name})" + (f", [video]({ep.video.name})" if ep.video else "") +
               (f", [depth]({ep.depth.name})" if ep.depth else "") + ")"]


def _episode_html(name: str, ep: Episode) -> str:
    head = f"<h3>{esc(name)}: {esc(ep.outcome)} after {ep.seconds:.1f} s ({esc(ep.terrain)} @ {ep.difficulty:g})</h3>"
    if ep.video is not None:
        view = (f'<video controls muted loop playsinline width=320 src="{data_uri(ep.video)}"></video>'
                f'<br><img alt="contact sheet of {esc(name)}" width=640 src="{data_uri(ep.sheet)}">')
    else:
        view = f'<img alt="contact sheet of {esc(name)}" width=640 src="{data_uri(ep.sheet)}">'
    depth = (f'<br><img alt="depth view of {esc(name)}" src="{data_uri(ep.depth)}">' if ep.depth else "")
    return f"<div class=policy>{head}{view}{depth}</div>"
