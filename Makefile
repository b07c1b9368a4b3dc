# Every target creates .venv on a fresh machine (only Python needed) and installs into it.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo demo-geo demo-field field-figures keys test fuzz bench lint results results-check docs tutorials clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.[dev]'
	touch $(STAMP)

# a target that needs only some extras installs only those (the demo: none)
$(VENV)/.installed-%: pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -e '.$(if $(filter base,$*),,[$*])'
	touch $@

demo: $(VENV)/.installed-base
	$(BIN)/hmapsearch demo

demo-geo: $(VENV)/.installed-geo
	$(BIN)/hmapsearch demo-geo

demo-field: $(VENV)/.installed-field
	$(BIN)/hmapsearch demo-field

# the README's map.png and plan.html screenshot (headless chromium), from one plan
field-figures: $(STAMP)
	$(BIN)/python -m hmapsearch.field.showcase docs/field

keys: $(STAMP)
	$(BIN)/python -m hmapsearch.cli.keyref docs/keys.md

# two test processes (pytest-xdist, a test file each at a time; TEST_WORKERS=0: one); on a cold
# cache the second to need a kernel waits for the first to compile it (tests/conftest.py).
# A fresh clone on a 2-core machine, cold, nothing else at full priority: `make test` took
# 10 min 9 s wall (the suite 532 s) with 2, against 992 s for the suite with 0
TEST_WORKERS ?= 2
test: $(STAMP)
	$(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadfile

# the fuzz suite (tests/fuzz) for FUZZ_MINUTES minutes, random seeds, many examples
FUZZ_MINUTES ?= 30
fuzz: $(STAMP)
	$(BIN)/python tests/fuzz/long_run.py $(FUZZ_MINUTES)

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

# the committed results: per-trial records, summaries, Markdown tables and the chart; the tables
# are pasted into docs/results.md, the README gets the short headline table
TRIALS ?= 1000
# the comms studies (comms/table1, comms/table2; a belief per vehicle): trials per row
COMMS_TRIALS ?= $(TRIALS)
# the scaling study (scale/n56 .. scale/n512; docs/how-to/scale.md): trials per cell
SCALE_TRIALS ?= 200
# the mixture study (scenarios/mixture/table2.toml, report seed 5119): trials per row
MIXTURE_TRIALS ?= $(TRIALS)
results: $(STAMP)
	$(BIN)/hmapsearch reproduce all --trials $(TRIALS) --out results --store-dir results/stores
	$(BIN)/hmapsearch reproduce particles --trials $(TRIALS) --out results/particles --store-dir results/stores
	$(BIN)/hmapsearch reproduce comms --trials $(COMMS_TRIALS) --out results/comms --store-dir results/stores
	$(BIN)/hmapsearch reproduce mixture --trials $(MIXTURE_TRIALS) --out results/mixture --store-dir results/stores
	$(BIN)/hmapsearch reproduce forecast --trials $(TRIALS) --seed 5119 --out results/forecast
	$(BIN)/hmapsearch reproduce scale --trials $(SCALE_TRIALS) --out results/scale --store-dir results/stores
	$(BIN)/hmapsearch results readme docs/how-to/scale.md results/scale
	for f in results results/particles results/forecast results/mixture results/comms; do \
	  $(BIN)/hmapsearch results readme docs/results.md $$f || exit 1; done
	$(BIN)/hmapsearch results readme README.md results --headline
	$(MAKE) field-figures

results-check: $(STAMP)
	$(BIN)/hmapsearch results check results
	$(BIN)/hmapsearch results check results/particles
	$(BIN)/hmapsearch results check results/comms
	$(BIN)/hmapsearch results check results/mixture
	$(BIN)/hmapsearch results check results/scale

# the documentation site (docs/ -> site/), warnings are errors; the tutorials run as it builds
docs: $(VENV)/.installed-docs
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

# the RL tutorial: trains a policy for a few minutes (RL_TRAIN_SECONDS, 300) and writes its page,
# docs/tutorials/rl-policy.md. PyTorch from the default index may bring GPU libraries; CPU wheels
# are enough: make tutorials TORCH="torch --index-url <PyTorch's CPU wheel index>"
TORCH ?= torch
$(VENV)/.installed-tutorials-torch:
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check $(TORCH)
	touch $@
tutorials: $(VENV)/.installed-tutorials-torch $(VENV)/.installed-tutorials
	$(BIN)/python docs/hooks.py docs/tutorials/rl/rl_policy.py docs/tutorials/rl-policy.md

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks scenarios

clean:
	rm -rf $(VENV) out build site src/*.egg-info
