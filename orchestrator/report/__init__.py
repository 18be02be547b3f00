"""What a person reads of a run: the report of a pipeline's store (`parkour report`: the success matrix, curves,
lineage, roll-out videos; `build`, `html`, `media`, `compare`, `seeds`) and the results page's matrices of the
committed checkpoints (`parkour results`, `make results`: `results`). It reads stage outputs and registry records and
writes files; no stage imports it."""
