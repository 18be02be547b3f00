"""What `parkour registry list|show|lineage` print, apart from the commands: the success-per-terrain summary of an
artifact's metrics, an evaluation's success matrix, and the lineage tree extended past imported checkpoints with the
ancestors their lineage.json recorded."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from orchestrator.keys import SIM_DEFAULTS
from stages.evaluate.table import EVALUATED_PREFIX

EVAL_PREFIX = "success/"  # an evaluation's metric per cell: success/<policy label>/<terrain>
TRAIN_PREFIX = "success_"  # a policy's training metric per terrain: success_<terrain>


def _ordered(found: dict[str, float], terrains=()) -> dict[str, float]:
    """`found` in the order of `terrains` (the artifact's), then alphabetical."""
    order = {t: i for i, t in enumerate(terrains)}
    return dict(sorted(found.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0])))


def terrain_success(metrics: dict[str, float], terrains=()) -> dict[str, float]:
    """{terrain: rate} of a policy's training metrics (success over the stage's last iterations: for a distillation
    a few sampled-action roll-outs a terrain), in the order of `terrains` (the artifact's), then alphabetical."""
    return _ordered({k[len(TRAIN_PREFIX):]: v for k, v in metrics.items() if k.startswith(TRAIN_PREFIX)}, terrains)


def evaluated_success(metrics: dict[str, float], terrains=()) -> dict[str, float]:
    """{terrain: rate} the policy's latest evaluation of each terrain measured (the evaluate stage attaches them)."""
    return _ordered({k[len(EVALUATED_PREFIX):]: v for k, v in metrics.items() if k.startswith(EVALUATED_PREFIX)},
                    terrains)


def eval_matrix(metrics: dict[str, float], labels=(), terrains=()
                ) -> tuple[list[str], list[str], dict[tuple[str, str], float]]:
    """(policy labels, terrains, {(label, terrain): rate}) of an evaluation artifact: in the order of `labels` and
    `terrains` (the evaluation's own) where given, then as found."""
    labels = dict.fromkeys(labels)
    terrains = dict.fromkeys(terrains)
    cells = {}
    for k, v in metrics.items():
        if k.startswith(EVAL_PREFIX) and k.count("/") >= 2:
            label, terrain = k[len(EVAL_PREFIX):].rsplit("/", 1)
            labels.setdefault(label)
            terrains.setdefault(terrain)
            cells[(label, terrain)] = v
    found = {k for k, _ in cells}, {t for _, t in cells}
    return [x for x in labels if x in found[0]], [t for t in terrains if t in found[1]], cells


def pct(v: float) -> str:
    return f"{v:.0%}"


def metrics_summary(kind: str, metrics: dict[str, float], terrains=()) -> str:
    """One cell of `registry list`: `matrix 3x5, mean 23%` for an evaluation (policies x terrains); for a policy its
    latest evaluated rates and its rates in training, each labelled (`evaluated: walk=10%  train: walk=50%`): a
    distillation's training figure is a few sampled-action roll-outs, not the evaluation's deterministic ones."""
    if kind == "evaluation":
        labels, terrains, cells = eval_matrix(metrics, (), terrains)
        if cells:
            mean = sum(cells.values()) / len(cells)
            return f"matrix {len(labels)}x{len(terrains)}, mean {pct(mean)}"  # policies x terrains
    trained = terrain_success(metrics, terrains) or ({"success": metrics["success"]} if "success" in metrics else {})
    parts = [f"{label}: " + " ".join(f"{t}={pct(v)}" for t, v in rates.items())
             for label, rates in (("evaluated", evaluated_success(metrics, terrains)), ("train", trained)) if rates]
    return "  ".join(parts) or "-"


def other_metrics(metrics: dict[str, float]) -> dict[str, float]:
    """The metrics not in the success summary (rewards, losses, ...)."""
    return {k: v for k, v in metrics.items()
            if not k.startswith((EVAL_PREFIX, TRAIN_PREFIX, EVALUATED_PREFIX)) and k != "success"}


# -- lineage --------------------------------------------------------------------------------------------------------
def recorded_tree(records: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The tree of a pack's lineage.json (records[0] is the packed artifact). Its refs name versions in the store
    that packed it, so the nodes say `recorded` and are never looked up here.

    An imported ancestor records no parents of its own; `registry pack` (registry/pack.py, lineage_records) writes
    the records of the lineage.json it came with right after it, so its origin is the next record (checked: same
    kind, the metrics it was imported with). The same pack imported twice shares one origin."""
    if not records:
        return None
    first: dict[str, int] = {}
    for i, r in enumerate(records):
        first.setdefault(str(r.get("ref", "")), i)
    origins: dict[str, int] = {}  # imported_from -> index of its origin record

    def origin(i: int) -> int | None:
        r, j = records[i], i + 1
        src = str(r.get("imported_from") or "")
        if j < len(records) and first.get(str(records[j].get("ref", ""))) == j:
            o = records[j]
            mine, theirs = r.get("metrics") or {}, o.get("metrics") or {}
            if o.get("kind") == r.get("kind") and all(mine.get(k) == v for k, v in theirs.items()):
                origins.setdefault(src, j)
                return j
        return origins.get(src)

    def node(i: int, path: tuple[int, ...]) -> dict[str, Any]:
        r = records[i]
        ref = str(r.get("ref", "?"))
        out: dict[str, Any] = {"ref": ref, "name": r.get("name") or ref.split("@")[0], "version": r.get("version"),
                               "kind": r.get("kind", "?"), "terrains": list(r.get("terrains") or []),
                               "content_key": r.get("content_key", ""), "recorded": True, "parents": []}
        if r.get("pipeline"):
            out["pipeline"] = r["pipeline"]
        parents = [first.get(p) for p in r.get("parents") or []]
        if r.get("imported_from"):
            out["imported_from"] = r["imported_from"]
            if not parents:
                parents = [origin(i)]
        for p, j in zip(r.get("parents") or [None] * len(parents), parents):
            if j is None:
                if p is not None:
                    out["parents"].append({"ref": p, "name": p.split("@")[0], "kind": "missing", "recorded": True,
                                           "parents": []})
            elif j not in path:
                out["parents"].append(node(j, (*path, j)))
        return out

    return node(0, (0,))


def full_lineage(registry, ref: str) -> dict[str, Any]:
    """`Registry.lineage(ref)`, with each imported artifact's recorded history under it (its `parents` are the
    origin's record in the lineage.json it was imported with)."""
    from registry import RegistryError
    from registry.contract import read_lineage

    tree = registry.lineage(ref)

    def visit(node: dict[str, Any]) -> None:
        for p in node["parents"]:
            visit(p)
        if node["parents"] or node.get("kind") == "missing":
            return
        try:
            rec = registry.resolve(node["ref"])
        except (RegistryError, ValueError):
            return
        src = rec.metadata.get("imported_from")
        if not src:
            return
        node["imported_from"] = src
        try:
            origin = recorded_tree(read_lineage(Path(rec.path)))
        except (OSError, ValueError):
            origin = None
        if origin is not None:
            node["parents"] = [origin]

    visit(tree)
    return tree


def lineage_label(node: dict[str, Any], root: bool = False) -> str:
    """A tree line (rich markup): the ref, its kind, where an import came from; recorded ancestors dimmed."""
    from rich.markup import escape

    ref = f"[bold]{escape(node['ref'])}[/]" if root else escape(node["ref"])
    text = f"{ref}  [dim]{escape(str(node['kind']))}[/]"
    if node.get("imported_from"):
        text += f"  [dim]imported from {escape(str(node['imported_from']))}[/]"
    return f"[dim]{text}[/]" if node.get("recorded") else text


def tree_has_recorded(node: dict[str, Any]) -> bool:
    return bool(node.get("recorded")) or any(tree_has_recorded(p) for p in node["parents"])


def success_table(kind: str, metrics: dict[str, float], metadata: dict[str, Any], terrains=()):
    """A rich Table: an evaluation's matrix (policy x terrain, each label with the ref it stands for), or a
    policy's success per terrain, its latest evaluation's and its training's side by side; None when the metrics
    hold neither."""
    from rich.table import Table

    table = Table(box=None, pad_edge=False, header_style="bold")
    if kind == "evaluation":
        refs = metadata.get("labels") or {}
        labels, terrains, cells = eval_matrix(metrics, refs, terrains)
        if not cells:
            return None
        table.add_column("policy", no_wrap=True)
        for t in terrains:
            table.add_column(t, justify="right", no_wrap=True)
        for label in labels:
            ref = refs.get(label, "")
            name = f"{label} ({ref})" if ref and ref.split("@")[0] != label else label
            table.add_row(name, *(pct(cells[(label, t)]) if (label, t) in cells else "-" for t in terrains))
        return table
    columns = {"evaluated": evaluated_success(metrics, terrains), "in training": terrain_success(metrics, terrains)}
    columns = {name: rates for name, rates in columns.items() if rates}
    if not columns:
        return None
    table.add_column("terrain", no_wrap=True)
    for name in columns:
        table.add_column(name, justify="right", no_wrap=True)
    for t in _ordered({t: 0.0 for rates in columns.values() for t in rates}, terrains):
        table.add_row(t, *(pct(rates[t]) if t in rates else "-" for rates in columns.values()))
    return table


def physics_line(rec) -> str | None:
    """'backend on device' an artifact was built with: as its stage recorded them (an `auto` device resolved), else
    its config's `env` (EnvConfig's physics by default); None for a kind that ran no simulation of its own."""
    env = rec.config.get("env") if isinstance(rec.config, dict) else None
    if "backend" in rec.metadata:
        return f"{rec.metadata['backend']} on {rec.metadata.get('device', 'cpu')}"
    if not isinstance(env, dict):
        return None
    return f"{env.get('backend', SIM_DEFAULTS['backend'])} on {env.get('device', SIM_DEFAULTS['device'])}"
