"""The position-command task (Rudin et al. 2022, Table 1): target (r*, psi*, t*), success S_L, and the curriculum.

Success runs on the env's tensors; the curriculum moves on the host, once per ended episode. Each env lives on one tile
(row = difficulty level, col = terrain). Promote a row on success, demote on failure;
a robot that solves the top row is sent to a random row so the top does not fill up (legged_gym's rule).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from sim.math import wrap_angle

if TYPE_CHECKING:
    from torch import Tensor

SUCCESS_DISTANCE = 0.25  # m, Table 1's S_L
SUCCESS_HEADING = 0.5  # rad


def success(base_xy: Tensor, heading: Tensor, target_xy: Tensor, target_heading: Tensor) -> Tensor:
    """S_L = 1{|r_xy - r*_xy| < 0.25} 1{|psi - psi*| < 0.5}, on the env's tensors."""
    close = (base_xy - target_xy).norm(dim=1) < SUCCESS_DISTANCE
    aligned = wrap_angle(heading - target_heading).abs() < SUCCESS_HEADING
    return close & aligned


class Curriculum:
    def __init__(self, num_envs: int, num_rows: int, col_of_env: np.ndarray, initial_max_row: int, enabled: bool,
                 rng: np.random.Generator):
        self.num_rows, self.enabled, self.rng = num_rows, enabled, rng
        self.cols = col_of_env.copy()
        top = min(initial_max_row, num_rows - 1) if enabled else num_rows - 1
        self.rows = rng.integers(0, top + 1, size=num_envs)

    def update(self, ids: np.ndarray, succeeded: np.ndarray) -> None:
        """Move the envs in `ids` (episode just ended) up on success and down on failure."""
        if not self.enabled or ids.size == 0:
            return
        rows = self.rows[ids] + np.where(succeeded, 1, -1)
        solved_top = rows >= self.num_rows
        rows[solved_top] = self.rng.integers(0, self.num_rows, size=int(solved_top.sum()))
        self.rows[ids] = np.clip(rows, 0, self.num_rows - 1)

    def set_rows(self, rows: np.ndarray) -> None:
        self.rows[:] = rows


def allocate_columns(num_envs: int, col_weights: np.ndarray) -> np.ndarray:
    """Spread envs over terrain columns in proportion to the columns' sample fractions, deterministically."""
    p = col_weights / col_weights.sum()
    counts = np.floor(p * num_envs).astype(int)
    remainder = num_envs - counts.sum()
    order = np.argsort(-(p * num_envs - counts), kind="stable")
    counts[order[:remainder]] += 1
    return np.repeat(np.arange(len(p)), counts)
