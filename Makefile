# One command each for the demo and the tests, from a fresh machine:
#   make demo    make test
# Each installs what is missing (Mesa's Vulkan driver on a CPU-only machine, .venv with the
# project and its dev extras) and skips what is already there.
SHELL := /bin/bash
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.hideseek-installed
# On these machines torch 2.13.0 is a CPU build on local disk; an unpinned torch pulls CUDA (GBs).
TORCH_SPEC ?= torch==2.13.0
PYTEST_ARGS ?=

.PHONY: all setup system chromium venv constraints demo test test-fast test-sim docs-results docs-throughput clean help
all: help
help:
	@echo "make demo | make test | make test-fast (no simulator) | make test-sim | make setup | make clean"

setup: system venv

system:
	@bash tools/install-vulkan.sh

# headless Chromium for the report test (tests/test_report.py); only the tests need it
chromium:
	@bash tools/install-chromium.sh

venv: $(STAMP)

$(STAMP): pyproject.toml constraints.txt
	@py=$$(bash tools/find-python.sh) || exit 1; \
	  [ -x $(PY) ] || { echo "creating $(VENV) with $$py"; $$py -m venv $(VENV); }
	$(PY) -m pip install -q --upgrade pip
	$(PY) -c "import torch" 2>/dev/null || $(PY) -m pip install -q "$(TORCH_SPEC)"
	@want=$$(sed -n 's/^# python \([0-9.]*\)$$/\1/p' constraints.txt); \
	  have=$$($(PY) -c 'import sys; print("%d.%d" % sys.version_info[:2])'); \
	  if [ "$$want" = "$$have" ]; then pins="-c constraints.txt"; \
	  else pins=""; echo "constraints.txt pins versions for Python $$want; on $$have the newest that fit are installed"; fi; \
	  echo "$(PY) -m pip install -q $$pins -e .[dev]"; $(PY) -m pip install -q $$pins -e ".[dev]"
	@touch $(STAMP)

# constraints.txt from the venv as it is (after an upgrade whose runs docs/ then reports)
constraints:
	@[ -x $(PY) ] || { echo "no $(VENV) yet: make setup first"; exit 1; }
	$(PY) tools/freeze_constraints.py constraints.txt
	@[ ! -e $(STAMP) ] || touch $(STAMP)

demo: setup
	$(VENV)/bin/hideseek demo

test: setup chromium
	$(PY) -m pytest -q $(PYTEST_ARGS)

test-fast: venv chromium
	$(PY) -m pytest -q -m "not sim" $(PYTEST_ARGS)

test-sim: setup
	$(PY) -m pytest -q -m sim $(PYTEST_ARGS)

# docs/results.md and docs/throughput.md from the run JSON they report, each from its own runs
# (the commands that make those runs: docs/closed_loop.md). The summaries are kept in
# docs/runs/perception/, docs/runs/throughput/ and docs/runs/baselines/, so the pages can be rebuilt from a fresh clone.
PERCEPTION ?= docs/runs/perception
WORLD ?= docs/runs/world
RESULTS ?= docs/runs/throughput
BASELINES ?= docs/runs/baselines
docs-results: venv
	@{ echo "# Results"; echo; \
	  echo "Produced by \`make docs-results\` from the run JSON under \`$(PERCEPTION)/\` and \`$(WORLD)/\`; the commands that make those runs"; \
	  echo "are in [closed_loop.md](closed_loop.md#results). The smoke suite and throughput: [throughput.md](throughput.md)."; echo; \
	  echo "## Learned relevancy against the groundtruth oracle, every object"; echo; \
	  $(VENV)/bin/hideseek eval table --backends $(PERCEPTION)/groundtruth.json $(PERCEPTION)/learned.json \
	    --ap $(PERCEPTION)/bench_relevancy.json; echo; \
	  $(VENV)/bin/hideseek eval table $(PERCEPTION)/groundtruth.json $(PERCEPTION)/learned.json; echo; \
	  echo "## The new world: held-out instances and styles, clutter 2 (not shipped weights: s12-cal with crops-w3, see perception.md)"; echo; \
	  $(VENV)/bin/hideseek eval table --backends $(WORLD)/suite_groundtruth_85.json $(WORLD)/suite_learned_w3.json \
	    --ap $(WORLD)/axes_100-115_s12.json; echo; \
	  $(VENV)/bin/hideseek eval table $(WORLD)/suite_groundtruth_85.json $(WORLD)/suite_learned_w3.json; echo; \
	  echo "## The new world with the pretrained backend, bayes (not shipped weights: p1-cal, see perception.md)"; echo; \
	  $(VENV)/bin/hideseek eval table --backends $(WORLD)/suite_groundtruth_85.json $(WORLD)/suite_pretrained_bayes.json \
	    --ap $(WORLD)/axes_100-115_pretrained.json; echo; \
	  echo "## The same, the kitchen's objects enrolled (8 photographs each; p1-cal-fusion)"; echo; \
	  $(VENV)/bin/hideseek eval table --backends $(WORLD)/suite_groundtruth_85.json $(WORLD)/suite_pretrained_enroll8_bayes.json \
	    --ap $(WORLD)/axes_100-115_pretrained.json; echo; \
	  echo "## The same, enrolled, with thresholds chosen with enrollment (p1-cal-fusion-enroll)"; echo; \
	  $(VENV)/bin/hideseek eval table --backends $(WORLD)/suite_groundtruth_85.json $(WORLD)/suite_pretrained_enroll8cal_bayes.json \
	    --ap $(WORLD)/axes_100-115_pretrained.json; echo; \
	  echo "## The same, enrolled, with the colour term and the evidence rule chosen with enrollment (p1-cal-fusion-enroll with colour)"; echo; \
	  $(VENV)/bin/hideseek eval table --backends $(WORLD)/suite_groundtruth_85.json $(WORLD)/suite_pretrained_enroll8colour_bayes.json \
	    --ap $(WORLD)/axes_100-115_pretrained.json; } > docs/results.md
	@echo "wrote docs/results.md"

docs-throughput: venv
	@{ echo "# The baselines, the smoke suite and throughput"; echo; \
	  echo "Produced by \`make docs-throughput\` from the run JSON under \`$(BASELINES)/\` and \`$(RESULTS)/\`; the commands"; \
	  echo "that make those runs are in [closed_loop.md](closed_loop.md#results)."; echo; \
	  echo "## The smoke suite"; echo; \
	  $(VENV)/bin/hideseek eval table $(RESULTS)/final_gt_w2.json; echo; \
	  echo "## The literature's baselines on 16 held-out kitchens"; echo; \
	  $(VENV)/bin/hideseek eval table $(BASELINES)/baselines_120-135.json; echo; \
	  echo "## The smoke suite with the literature's baselines"; echo; \
	  $(VENV)/bin/hideseek eval table $(BASELINES)/smoke.json; echo; \
	  echo "## Throughput"; echo; \
	  $(VENV)/bin/hideseek eval table --scaling $(BASELINES)/smoke_w1.json $(BASELINES)/smoke.json \
	    --estimate hideseek-v1 --reuse $(RESULTS)/bench_sim.json; echo; \
	  echo "## Where a loop's time goes"; echo; \
	  $(VENV)/bin/hideseek eval table --loop $(RESULTS)/bench_loop_777_before.json $(RESULTS)/bench_loop_777.json \
	    $(RESULTS)/bench_loop_777_new.json; echo; \
	  echo "## What if PhysX iterated less (\`bench loop --solver-iterations\`: a what-if, not the task's physics)"; echo; \
	  $(VENV)/bin/hideseek eval table --loop $(RESULTS)/bench_loop_777_si15.json $(RESULTS)/bench_loop_777_si8.json \
	    $(RESULTS)/bench_loop_777_si4.json; \
	  } > docs/throughput.md
	@echo "wrote docs/throughput.md"

clean:
	rm -rf $(VENV) *.egg-info .pytest_cache
