# anc: `make all` runs the pipeline on the shipped traces, `make test` runs the tests.
# Both install first (a .venv beside this file); every stage is a file target, so make caches it.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
ANC    := $(BIN)/anc
STAMP  := $(VENV)/.installed
SEED   ?= 0
ART    := artefacts

BASELINE_REPLAYS := $(foreach t,low high,$(foreach b,straight wave,$(ART)/replay-$(t)-$(b).h5))
NETS := $(foreach n,timing wave position presence,$(ART)/$(n).h5)

.PHONY: install test test-long all bench clean traces golden

# a command that fails (a bar not met) must not leave its target looking up to date
.DELETE_ON_ERROR:

all: install $(NETS) $(BASELINE_REPLAYS)

# the pretrained nets, one file each (each net has its own random stream: same as `all`)
$(NETS): $(ART)/%.h5: $(STAMP)
	$(ANC) pretrain $* --seed $(SEED) --out-dir $(ART)

# the golden weights the tests compare against (remake only on purpose, and say why)
golden: install
	$(ANC) pretrain all --seed 0 --out-dir tests/golden

# the shipped human traces (committed; `make traces` remakes them from the bots)
traces: install
	$(ANC) record --bot low --seed 1 --seconds 40 --out traces/low.h5
	$(ANC) record --bot high --seed 1 --seconds 40 --out traces/high.h5

$(ART)/replay-%-straight.h5: traces/%.h5 $(STAMP)
	$(ANC) replay --trace $< --baseline straight --out $@

$(ART)/replay-%-wave.h5: traces/%.h5 $(STAMP)
	$(ANC) replay --trace $< --baseline wave --out $@

install: $(STAMP)

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --disable-pip-version-check -e '.[dev]'
	touch $@

test: install
	$(BIN)/ruff check anc_cli tests bench
	$(BIN)/python -m pytest -q

test-long: install
	ANC_LONG=1 $(BIN)/python -m pytest -q -m long

bench: install
	@for b in bench/*.py; do [ -e "$$b" ] || continue; echo "== $$b"; $(BIN)/python "$$b"; done

clean:
	find $(ART) -mindepth 1 ! -name README.md -delete
