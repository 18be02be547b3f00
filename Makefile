# Two entry points for a fresh machine: `make demo` and `make test`. Both create .venv if missing.
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow install bench clean results

$(STAMP): pyproject.toml
	@test -x $(BIN)/python || $(PY) -m venv $(VENV) || python3 -m venv $(VENV)
	# torch first, pinned: 2.13.0 is the local CPU wheel; an unpinned torch pulls a multi-GB CUDA build.
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[test]'
	@touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/parkour pipeline run pipelines/demo.yaml
	$(BIN)/parkour report pipelines/demo.yaml --out reports/demo
	$(BIN)/parkour registry list

# the current matrix of the committed checkpoints (checkpoints/matrix.yaml) into docs/results.md (~11 min, 2 cores)
results: $(STAMP)
	$(BIN)/parkour results --spec checkpoints/matrix.yaml --into docs/results.md

test: $(STAMP)
	$(BIN)/python -m pytest -q

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow

bench: $(STAMP)
	$(BIN)/parkour bench env --num-envs 256 --obs expert --json
	$(BIN)/parkour bench env --num-envs 256 --obs both --json
	$(BIN)/parkour bench student --json
	$(BIN)/parkour bench train --config experiments/laptop/pipeline.yaml --stage expert_climb --json

clean:
	rm -rf .parkour reports
