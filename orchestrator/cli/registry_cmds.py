"""`parkour registry list|show|lineage|promote|export|pack|ui`."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer

from orchestrator.clitools import fail, print_json
from stages.base import POLICY_ARTIFACT_KINDS as POLICY_KINDS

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


def _metrics(m: dict[str, float], limit: int = 3) -> str:
    items = sorted(m.items())
    text = ", ".join(f"{k}={v:.3g}" for k, v in items[:limit])
    return text + (f" (+{len(items) - limit})" if len(items) > limit else "")


@app.command("list")
def list_cmd(kind: Optional[str] = typer.Option(None, "--kind", help="expert, foundation, finetuned, evaluation."),
             as_json: bool = _JSON) -> None:
    """All registered artifact versions."""
    from registry import Registry

    rows = Registry().list(kind=kind)
    if as_json:
        print_json([r.summary() for r in rows])
        return
    from rich.console import Console
    from rich.table import Table

    table = Table("name", "version", "kind", "aliases", "parents", "content key", "metrics", box=None)
    for r in rows:
        table.add_row(r.name, str(r.version), r.kind, ", ".join(r.aliases), ", ".join(r.parents) or "-",
                      r.content_key[:12], _metrics(r.metrics))
    Console().print(table if rows else "the registry is empty")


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
    from rich.pretty import Pretty

    c = Console()
    c.print(f"[bold]{rec.ref}[/]  {rec.kind}  aliases: {', '.join(rec.aliases) or '-'}")
    rows = [("path", rec.path), ("content key", rec.content_key), ("digest", rec.digest[:16]),
            ("stage", f"{rec.stage_id} ({rec.stage_kind}) in {rec.pipeline}"),
            ("terrains", ", ".join(rec.terrains) or "-"), ("parents", ", ".join(rec.parents) or "-"),
            ("mlflow", f"model {rec.model_id}, run {rec.run_id}")]
    if rec.metadata.get("num_threads"):
        rows.append(("threads", f"{rec.metadata['num_threads']} (a rerun at another count draws other floats)"))
    if rec.metadata.get("imported_from"):
        rows.append(("imported", f"{rec.metadata['imported_from']} (was {rec.metadata.get('origin') or '?'})"))
    for label, value in rows:
        c.print(f"  {label:>11}: {value}")
    for label, value in (("metrics", rec.metrics), ("config", rec.config), ("env spec", rec.env_spec)):
        if value:
            c.print(f"  {label:>11}:", Pretty(value))
    if problem:  # after the record: what is damaged, on stderr, exit 1
        fail(problem, 1)


@app.command("lineage")
def lineage_cmd(ref: str = _REF, as_json: bool = _JSON) -> None:
    """The tree of artifacts this one was made from, down to the experts."""
    from registry import Registry, RegistryError

    try:
        tree = Registry().lineage(ref)
    except (RegistryError, ValueError) as e:
        fail(str(e))
    if as_json:
        print_json(tree)
        return
    from rich.console import Console
    from rich.tree import Tree

    def add(parent, node) -> None:
        branch = parent.add(f"{node['ref']}  [dim]{node['kind']}[/]")
        for p in node["parents"]:
            add(branch, p)

    root = Tree(f"[bold]{tree['ref']}[/]  [dim]{tree['kind']}[/]")
    for p in tree["parents"]:
        add(root, p)
    Console().print(root)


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
    """The MLflow UI on the embedded store (runs, curves, models, aliases)."""
    import subprocess

    from registry.home import artifact_root, tracking_uri

    uri = tracking_uri()
    cmd = [sys.executable, "-m", "mlflow", "ui", "--backend-store-uri", uri, "--host", host, "--port", str(port)]
    if uri.startswith("sqlite:"):
        cmd += ["--default-artifact-root", artifact_root().as_uri()]
    typer.echo(" ".join(cmd))
    try:
        raise typer.Exit(subprocess.call(cmd))
    except KeyboardInterrupt:
        raise typer.Exit(0) from None


def register_top_level(root: typer.Typer) -> None:
    """No top-level commands."""
