"""Upper bounds on the sizes a stage config asks for. Each lies far above any run this project makes (paper scale:
4096 envs, 1500 iterations, 1000 roll-outs a cell) and below what exhausts memory or never ends, so a slip of the
keyboard (three zeros too many) is a load error naming the field, not an out-of-memory crash hours into a run.
Each bound's text is its reason, and becomes part of the field's description."""

from __future__ import annotations

MAX_NUM_ENVS = 65_536
NUM_ENVS_BOUND = ("at most 65 536 (memory: an env holds ~0.5 MB for an expert, ~1.5 MB with depth images, "
                  "so 2^16 envs fill the largest GPU)")

MAX_ITERATIONS = 1_000_000
ITERATIONS_BOUND = ("at most 10^6 (the paper trains 1500; a probe's 10^5 runs until stopped by hand; at paper scale "
                    "10^6 would take years)")

MAX_EPISODES = 100_000
EPISODES_BOUND = ("at most 100 000 (time: 10^5 roll-outs already give a 95 % interval of ±0.3 %; the paper evaluates "
                  "1000)")
