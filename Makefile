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

.PHONY: install test test-long all bench clean traces

all: install $(BASELINE_REPLAYS)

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
