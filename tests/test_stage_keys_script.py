"""scripts/stage_keys.py, the listing `make keys-check` diffs: every product pipeline loads and is keyed."""
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_product_pipeline_is_listed_with_its_keys():
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "stage_keys.py")], capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert not [line for line in out if line.startswith("SKIP pipelines/") and "/profiles/" not in line]
    demo = {line.split()[1]: line.split()[3] for line in out if line.startswith("pipelines/demo.yaml ")}
    assert {"distill", "finetune", "evaluate"} <= demo.keys()
    assert len(set(demo.values())) == len(demo)  # one key a stage
    assert any(line.startswith("lineage lt_distill_walk ") for line in out)
