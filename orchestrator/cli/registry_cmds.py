"""`parkour registry list|show|lineage|promote|export|pack|ui`."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from orchestrator.clitools import fail, print_json
from registry.contract import POLICY_ARTIFACT_KINDS as POLICY_KINDS

app = typer.Typer(no_args_is_help=True)

_REF = typer.Argument(..., help="name@v3, name@alias (latest, champion, ...) or a bare name (= latest).")
_JSON = typer.Option(False, "--json", help="Machine-readable output.")


def _resolve(ref: str):
    from registry import Registry, RegistryError

    try:
        return Registry().resolve(ref)
    except (RegistryError, ValueError) as e:
        fail(str(e))


def _check_files(rec, full: bool = False) -> None:
    """Fail (exit 1) naming a damaged artifact and how to rebuild it."""
    from registry import Registry

    problem = Registry().damage(rec, full=full)
    if problem:
        fail(problem, 1)


def _print_trimmed(console, renderable) -> None:
    """Print without the padding rich adds after a table's last column (lines as long as their text)."""
    with console.capture() as out:
        console.print(renderable)
    typer.echo("\n".join(line.rstrip() for line in out.get().splitlines()))


def _known_kinds(rows) -> list[str]:
    from registry.contract import ARTIFACT_KINDS

    return [*ARTIFACT_KINDS, *sorted({r.kind for r in rows} - set(ARTIFACT_KINDS))]


@app.command("list")
def list_cmd(kind: Optional[str] = typer.Option(None, "--kind", help="expert, foundation, finetuned, evaluation, ..."),
             wide: bool = typer.Option(False, "--wide", help="Also parents, content keys, terrains and the other "
                                       "metrics, in lines as long as they need."),
             as_json: bool = _JSON) -> None:
    """All registered artifact versions: full refs, kind, aliases, success per terrain."""
    from registry import Registry

    registry = Registry()
    rows = registry.list()
    if kind is not None:
        known = _known_kinds(rows)
        if kind not in known:
            fail(f"--kind: unknown kind {kind!r}; known kinds: {', '.join(known)}")
        rows = [r for r in rows if r.kind == kind]
    if as_json:
        print_json([{**r.summary(), **({k: r.metadata[k] for k in ("group", "seed") if k in r.metadata})}
                    for r in rows])
        return
    if not rows:
        what = f"no {kind} artifacts in" if kind else "nothing registered in"
        typer.echo(f"{what} the registry at {registry.home}")
        return
    from rich.console import Console
    from rich.table import Table

    from orchestrator.registry_view import metrics_summary, other_metrics

    table = Table(box=None, pad_edge=False, header_style="bold")
    grouped = any(r.metadata.get("group") for r in rows)  # replicates: their group and seed (orchestrator/expand.py)
    for name in ("artifact", "kind", *(("group",) if grouped else ()), "aliases",
                 *(("parents", "content key", "terrains") if wide else ())):
        table.add_column(name, no_wrap=True)
    table.add_column("success per terrain", overflow="fold")
    if wide:
        table.add_column("other metrics", overflow="fold")
    for r in rows:
        cells = [r.ref, r.kind, ", ".join(r.aliases) or "-"]
        if grouped:
            cells.insert(2, f"{r.metadata['group']} seed {r.metadata.get('seed')}" if r.metadata.get("group") else "-")
        if wide:
            cells += [", ".join(r.parents) or "-", r.content_key[:12], ", ".join(r.terrains) or "-"]
        cells.append(metrics_summary(r.kind, r.metrics, r.terrains))
        if wide:
            cells.append(" ".join(f"{k}={v:.3g}" for k, v in sorted(other_metrics(r.metrics).items())) or "-")
        table.add_row(*cells)
    console = Console(highlight=False)
    width = console.width
    if wide:  # nothing folded: one line per version, for grep and wide terminals
        width = 10_000
    else:  # never cut a ref: widen past the terminal rather than truncate one
        fixed = [max(len(c) for c in col) for col in zip(*((r.ref, r.kind, ", ".join(r.aliases) or "-")
                                                            for r in rows))]
        width = max(width, sum(fixed) + 2 * len(fixed) + 16)
        if grouped:
            width += max(len(str(r.metadata.get("group", ""))) for r in rows) + 10
    _print_trimmed(Console(highlight=False, width=width, force_terminal=console.is_terminal), table)


@app.command("show")
def show_cmd(ref: str = _REF, as_json: bool = _JSON) -> None:
    """Everything recorded about one artifact version."""
    from registry import Registry

    rec = _resolve(ref)
    problem = Registry().damage(rec)
    if as_json:
        print_json({**rec.to_json(), "damage": problem})
        if problem:
            fail(problem, 1)
        return
    from rich.console import Console
    from rich.markup import escape
    from rich.padding import Padding

    from orchestrator.registry_view import other_metrics, physics_line, success_table
    from registry.mirror import flatten_params

    c = Console(highlight=False, soft_wrap=True)  # soft wrap: a path stays one line, pasteable
    c.print(f"[bold]{escape(rec.ref)}[/]  {rec.kind}  aliases: {escape(', '.join(rec.aliases) or '-')}")
    rows = [("path", rec.path), ("content key", rec.content_key), ("digest", rec.digest[:16]),
            ("stage", f"{rec.stage_id} ({rec.stage_kind}) in {rec.pipeline}"),
            ("terrains", ", ".join(rec.terrains) or "-"), ("parents", ", ".join(rec.parents) or "-"),
            ("mlflow", f"model {rec.model_id}, run {rec.run_id}")]
    if rec.metadata.get("group"):
        seeds = ", ".join(str(s) for s in rec.metadata.get("group_seeds") or ())
        rows.append(("group", f"{rec.metadata['group']}: seed {rec.metadata.get('seed')} of {seeds}"))
    if rec.metadata.get("num_threads"):
        rows.append(("threads", f"{rec.metadata['num_threads']} (a rerun at another count draws other floats)"))
    if (sim := physics_line(rec)) is not None:
        rows.append(("physics", sim))
    if rec.metadata.get("imported_from"):
        rows.append(("imported", f"{rec.metadata['imported_from']} (was {rec.metadata.get('origin') or '?'})"))
    for label, value in rows:
        c.print(f"  {label:>11}: {value}", markup=False)
    table = success_table(rec.kind, rec.metrics, rec.metadata, rec.terrains)
    if table is not None:
        what = "success (episodes at the target)" if rec.kind == "evaluation" else \
            "success per terrain (evaluated: its latest evaluation; in training: the stage's own roll-outs)"
        c.print(f"  {what}:")
        # at its natural width: a console too narrow for the matrix would drop whole terrain columns
        _print_trimmed(Console(highlight=False, width=10_000, force_terminal=c.is_terminal),
                       Padding(table, (0, 0, 0, 4)))
    if rec.kind == "evaluation":  # its replicate groups: each seed, the mean over seeds, the IQM (compare_cmds)
        from orchestrator.cli.compare_cmds import evaluation_group_lines

        for line in evaluation_group_lines(Registry(), rec):
            c.print(line, markup=False)
    rest = other_metrics(rec.metrics)
    if rest:
        c.print(f"  {'metrics':>11}: " + ", ".join(f"{k}={v:.4g}" for k, v in sorted(rest.items())), markup=False)
    for label, value in (("config", rec.config), ("env spec", rec.env_spec)):
        if value:  # one `key.path = value` line per field: the MLflow params' names, paths kept whole
            c.print(f"  {label:>11}:")
            for k, v in flatten_params(value).items():
                c.print(f"    {k} = {v}", markup=False)
    if problem:  # after the record: what is damaged, on stderr, exit 1
        fail(problem, 1)


@app.command("lineage")
def lineage_cmd(ref: str = _REF, as_json: bool = _JSON) -> None:
    """The tree of artifacts this one was made from, down to the experts; an imported checkpoint's ancestors as its
    lineage.json recorded them (dimmed: versions in the store that packed it)."""
    from registry import Registry, RegistryError

    from orchestrator.registry_view import full_lineage, lineage_label

    try:
        tree = full_lineage(Registry(), ref)
    except (RegistryError, ValueError) as e:
        fail(str(e))
    if as_json:
        print_json(tree)
        return
    from rich.console import Console
    from rich.tree import Tree

    shown: set[tuple[str, str]] = set()

    def add(parent, node) -> None:
        key = (node["ref"], node.get("content_key", ""))
        if key in shown and node["parents"]:  # a shared ancestor: its tree once
            parent.add(lineage_label(node) + "  [dim](ancestors as above)[/]")
            return
        shown.add(key)
        branch = parent.add(lineage_label(node))
        for p in node["parents"]:
            add(branch, p)

    root = Tree(lineage_label(tree, root=True))
    for p in tree["parents"]:
        add(root, p)
    console = Console(highlight=False)
    _print_trimmed(Console(highlight=False, width=10_000, force_terminal=console.is_terminal), root)  # never cut


@app.command("promote")
def promote_cmd(ref: str = _REF, alias: str = typer.Argument(..., help="e.g. champion.")) -> None:
    """Point an alias (champion, or your own) at a version."""
    from registry import Registry, RegistryError

    try:
        rec = Registry().promote(ref, alias)
    except (RegistryError, ValueError) as e:
        fail(str(e))
    typer.echo(f"{rec.name}@{alias} -> v{rec.version}")


@app.command("export")
def export_cmd(ref: str = _REF,
               fmt: str = typer.Option(..., "--format", help="onnx or torchscript."),
               out: Optional[Path] = typer.Option(None, "--out", help="Output file (default: ./<name>-v<N>.<ext>).")
               ) -> None:
    """Export a policy for deployment (with its depth-preprocessing parameters)."""
    if fmt not in ("onnx", "torchscript"):
        fail(f"--format: expected onnx or torchscript, got {fmt!r}")
    rec = _resolve(ref)
    if rec.kind not in POLICY_KINDS:
        fail(f"{rec.ref} is a {rec.kind} artifact; only policies ({', '.join(POLICY_KINDS)}) can be exported")
    _check_files(rec, full=True)
    try:
        from stages.export import export_policy
    except ImportError as e:
        fail(f"policy export is not available (stages.export.export_policy: {e})")
    out = out or Path(f"{rec.name}-v{rec.version}.{'onnx' if fmt == 'onnx' else 'pt'}")
    try:
        written = export_policy(Path(rec.path), fmt, out)
    except (ValueError, FileNotFoundError, RuntimeError) as e:
        fail(f"export of {rec.ref} failed: {e}", 1)
    typer.echo(f"{rec.ref} -> {written or out}")


@app.command("pack")
def pack_cmd(ref: str = _REF, out: Path = typer.Argument(..., help="Directory to write (new, or an earlier pack)."),
             policy_only: bool = typer.Option(False, "--policy-only", help="Drop the critic, optimizer and teachers "
                                              "from policy.pt (evaluate / export / start from it; not resume).")
             ) -> None:
    """Write a policy's files and its lineage.json to a directory, for a pipeline's `import` stage."""
    from registry import Registry, RegistryError
    from registry.pack import pack

    try:
        written = pack(Registry(), ref, out, policy_only=policy_only)
    except (RegistryError, ValueError) as e:
        fail(str(e))
    size = sum(f.stat().st_size for f in written.iterdir()) / 2 ** 20
    typer.echo(f"{ref} -> {written} ({size:.1f} MB)")


@app.command("ui")
def ui_cmd(host: str = typer.Option("127.0.0.1", "--host"), port: int = typer.Option(5000, "--port")) -> None:
    """The MLflow UI on the store (runs, curves, models, aliases) until Ctrl-C; its server stops with it."""
    from orchestrator.clitools import sigterm_as_interrupt
    from orchestrator.ui_server import port_in_use, serve, server_command
    from registry.home import artifact_root, parkour_home, tracking_uri

    problem = port_in_use(host, port)
    if problem:
        fail(f"--port {port}: {host}:{port} is in use ({problem}); choose another port")
    uri = tracking_uri()
    cmd = server_command(uri, artifact_root() if uri.startswith("sqlite:") else None, host, port)
    url = f"http://{host}:{port}"
    log = parkour_home() / "ui.log"
    typer.echo(f"MLflow UI on {uri}: {url}  (starting; its log: {log})")
    sigterm_as_interrupt()
    code = serve(cmd, url, log, lambda line: typer.echo(line, err=line.startswith("error:")))
    raise typer.Exit(code)


def register_top_level(root: typer.Typer) -> None:
    """No top-level commands."""
