"""The content key of every stage of every pipeline under pipelines/ and experiments/, of every expert probe and of
every entry of the committed checkpoints' lineage.json: a refactor that must not invalidate caches or change what a
checkpoint's lineage names is checked by diffing this listing before and after (`make keys-check BASE=<commit>`).

usage: python scripts/stage_keys.py [ROOT]        the listing of ROOT (a checkout, default this one), with ROOT's code
       python scripts/stage_keys.py --base COMMIT  this checkout's keys against COMMIT's (a temporary worktree): each
                                                   entry both have must keep its key; exit 1 and the changes if not
The code version is pinned (PARKOUR_CODE_VERSION), so only configs and inputs enter the keys, and absolute paths
under ROOT are written as ROOT/..., so two checkouts compare. A file that does not load (e.g. an experiment importing
a retired checkpoint) is listed as SKIP with its error's first line.
"""
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

os.environ["PARKOUR_CODE_VERSION"] = "pinned"
HERE = Path(__file__).resolve().parents[1]
ROOT = Path(sys.argv[1] if len(sys.argv) == 2 else HERE).resolve()
sys.path.insert(0, str(ROOT))

import yaml  # noqa: E402

from orchestrator.keys import content_key  # noqa: E402
from orchestrator.loader import load_pipeline  # noqa: E402
from orchestrator.schema import StageRef  # noqa: E402
from stages.base import config_class  # noqa: E402


def _first_line(e: Exception) -> str:
    return f"{type(e).__name__}: {str(e).splitlines()[0].replace(str(ROOT), 'ROOT')[:200]}" if str(e) else repr(e)


def _portable(cfg):
    path = getattr(cfg, "path", None)
    if isinstance(path, str) and path.startswith(str(ROOT)):
        return cfg.model_copy(update={"path": path.replace(str(ROOT), "ROOT")})
    return cfg


def pipelines() -> None:
    for f in sorted(p for d in ("pipelines", "experiments") for p in (ROOT / d).rglob("*.y*ml")):
        rel = f.relative_to(ROOT)
        try:
            p = load_pipeline(f)
        except Exception as e:  # noqa: BLE001 - any file that does not load is listed, not fatal
            print(f"SKIP {rel}: {_first_line(e)}")
            continue
        keys: dict[str, str] = {}
        for sid in p.order:
            st = p.stages[sid]
            dig = lambda r: keys[r.stage] if isinstance(r, StageRef) else str(r)  # noqa: E731
            digests = {n: [dig(r) for r in v] if isinstance(v, list) else dig(v) for n, v in st.inputs.items()}
            keys[sid] = content_key(st.kind, _portable(st.config), digests)
            print(f"{rel} {sid} {st.kind} {keys[sid]}")


def probes_and_lineage() -> None:
    for f in sorted((ROOT / "experiments" / "probes").glob("*.yaml")):
        try:
            cfg = config_class("expert").model_validate(yaml.safe_load(f.read_text()))
            print(f"probe {f.relative_to(ROOT)} expert {content_key('expert', cfg, {})}")
        except Exception as e:  # noqa: BLE001
            print(f"SKIP probe {f.relative_to(ROOT)}: {_first_line(e)}")
    for lin in sorted((ROOT / "checkpoints").glob("*/lineage.json")):
        for rec in json.loads(lin.read_text()):
            what = f"lineage {lin.parent.name} {rec['ref']} {rec.get('stage_kind')}"
            try:
                cfg = config_class(rec["stage_kind"]).model_validate(rec["config"], context={"base_dir": lin.parent})
                print(what, content_key(rec["stage_kind"], cfg, {"parents": rec.get("parents", [])}))
            except Exception as e:  # noqa: BLE001
                print(f"SKIP {what}: {_first_line(e)}")


def _listing(root: Path) -> dict[str, str]:
    out = subprocess.run([sys.executable, __file__, str(root)], capture_output=True, text=True, check=True).stdout
    return {k: v for k, _, v in (line.rpartition(" ") for line in out.splitlines() if not line.startswith("SKIP"))}


def against(base: str) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(["git", "-C", str(HERE), "worktree", "add", "-q", "--detach", f"{tmp}/base", base], check=True)
        try:
            old, new = _listing(Path(tmp) / "base"), _listing(HERE)
        finally:
            subprocess.run(["git", "-C", str(HERE), "worktree", "remove", "--force", f"{tmp}/base"], check=True)
    both = old.keys() & new.keys()
    changed = sorted(k for k in both if old[k] != new[k])
    for k in changed:
        print(f"changed: {k} {old[k]} -> {new[k]}")
    print(f"{len(both)} keys in both, {len(changed)} changed; {len(new.keys() - old.keys())} new here, "
          f"{len(old.keys() - new.keys())} only in {base}")
    print("IDENTICAL" if not changed else "KEYS CHANGED")
    return 1 if changed else 0


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--base":
        sys.exit(against(sys.argv[2]))
    pipelines()
    probes_and_lineage()
