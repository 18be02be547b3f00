"""The success-rate matrix in the layout of the paper's Table 3: terrains as rows, policies as columns.

The best rate of each row, and every rate within 0.5 points of it, is bold (the paper's rule). Every rate carries
its 95 % Wilson score interval: with tens of roll-outs a cell, the interval is what tells two policies apart.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import asdict, dataclass

BOLD_WITHIN = 0.5  # percentage points
# the metric an evaluation attaches to each policy it evaluated: eval_success_<terrain> (`registry list` shows it)
EVALUATED_PREFIX = "eval_success_"

# Row groups of Table 3; a terrain outside them is listed last, in the order given.
TABLE3_GROUPS = (
    ("walk", "climb", "climb_down", "jump", "tables", "rock_pile", "low_wall", "beams", "stepping_stones"),
    ("parkour_line", "scan", "rubble"),
    ("scan_test", "arranged_rocks", "gap_climb", "climb_down_stones"),
)


Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile


def wilson_interval(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """95 % Wilson score interval of a success probability from `successes` of `n` (in [0, 1]; (0, 1) for n = 0)."""
    if n <= 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class Cell:
    policy: str
    terrain: str
    success_rate: float  # in [0, 1]
    episodes: int  # roll-outs counted
    distinct_courses: int | None = None  # None: from a matrix written before courses were counted

    @property
    def successes(self) -> int:
        return int(round(self.success_rate * self.episodes))

    @property
    def interval(self) -> tuple[float, float]:
        return wilson_interval(self.successes, self.episodes)

    def to_dict(self) -> dict:
        lo, hi = self.interval
        return {**asdict(self), "ci_low": lo, "ci_high": hi}


class SuccessMatrix:
    def __init__(self, cells: list[Cell], policies: list[str] | None = None, terrains: list[str] | None = None,
                 column_groups: dict[str, str] | None = None):
        self.cells = {(c.policy, c.terrain): c for c in cells}
        self.policies = policies or list(dict.fromkeys(c.policy for c in cells))
        # policy -> the group its column belongs to (Table 3's experts / foundation / fine-tuned, or a pipeline's
        # imported / trained here): shown as a row under the header
        self.column_groups = dict(column_groups or {})
        given = terrains or list(dict.fromkeys(c.terrain for c in cells))
        self.groups = [[t for t in g if t in given] for g in TABLE3_GROUPS]
        rest = [t for t in given if not any(t in g for g in TABLE3_GROUPS)]
        self.groups = [g for g in self.groups + [rest] if g]

    @property
    def terrains(self) -> list[str]:
        return [t for g in self.groups for t in g]

    def rate(self, policy: str, terrain: str) -> float | None:
        c = self.cells.get((policy, terrain))
        return None if c is None else 100.0 * c.success_rate

    def bold(self, policy: str, terrain: str) -> bool:
        rates = [r for p in self.policies if (r := self.rate(p, terrain)) is not None]
        r = self.rate(policy, terrain)
        # a row where nothing succeeds has no best policy to mark
        return r is not None and bool(rates) and max(rates) > 0 and r >= max(rates) - BOLD_WITHIN

    def cell_text(self, policy: str, terrain: str) -> str:
        """'45.0 (38–52)': the rate and its 95 % interval in %, '–' for a cell not evaluated."""
        c = self.cells.get((policy, terrain))
        if c is None:
            return "–"
        lo, hi = c.interval
        return f"{100 * c.success_rate:.1f} ({100 * lo:.0f}–{100 * hi:.0f})"

    def to_json(self) -> str:
        return json.dumps([c.to_dict() for c in self.cells.values()], indent=2)

    def to_csv(self) -> str:
        out = io.StringIO()
        w = csv.writer(out)
        w.writerow(["terrain", *self.policies])
        for t in self.terrains:
            w.writerow([t, *[("" if (r := self.rate(p, t)) is None else f"{r:.1f}") for p in self.policies]])
        return out.getvalue()

    def to_markdown(self) -> str:
        lines = ["| Terrain | " + " | ".join(self.policies) + " |",
                 "|---|" + "---:|" * len(self.policies)]
        if self.column_groups:
            lines.append("| *policy* | " + " | ".join(f"*{self.column_groups.get(p, '')}*" for p in self.policies)
                         + " |")
        for gi, group in enumerate(self.groups):
            if gi:  # the paper's \midrule between row groups
                lines.append("| | " + " | ".join("" for _ in self.policies) + " |")
            for t in group:
                cells = []
                for p in self.policies:
                    text = self.cell_text(p, t)
                    cells.append(f"**{text}**" if self.bold(p, t) else text)
                lines.append(f"| `{t}` | " + " | ".join(cells) + " |")
        return "\n".join(lines) + "\n"

    @classmethod
    def from_json(cls, text: str) -> "SuccessMatrix":
        fields = set(Cell.__dataclass_fields__)
        return cls([Cell(**{k: v for k, v in d.items() if k in fields}) for d in json.loads(text)])
