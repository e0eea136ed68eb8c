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
EVOLVED := $(ART)/evolved-low.h5 $(ART)/evolved-high.h5
EVOLVED_REPLAYS := $(ART)/replay-low.h5 $(ART)/replay-high.h5
NOBALL_REPLAYS := $(ART)/replay-low-noball.h5 $(ART)/replay-high-noball.h5
WORKERS ?= 2
DRAWS ?= 12  # fresh noise draws each evolved robot is also played on (learnt, or lucky?)
# the experiments' runs are anc evolve's presets (anc evolve --help lists each with its
# options): low and high are make all's experiments 2 and 1 (a win scored at the gap's exit
# plus 2 cm per bend-second saved, counted at the bending's rate over the trace's time, and
# 0.15 bend-seconds spent for each second the win takes; the 5-flop's ball weight evolved
# from 0, the touch gene and the latch: 194 genes; the low run starts a climb again when it
# has not won after 200 mutants; the high run compares winners to 1 cm, the parent replayed
# beside each mutant), partners make all's
# partner-pool robots, paper-low and paper-high the paper's budgets (make paper). Options in
# EVOLVE_EXTRA go beside the preset and override it (EVOLVE_EXTRA="--children 4"); docs:
# docs/experiments.md, "Where the experiments stand"
PRESET_low ?= low
PRESET_high ?= high
EVOLVE_EXTRA ?=
# the ablation of the sweeps: the paper's rules (no price on bending, the ball's centre as
# h_f, SPEC's 192 genes), at make all's budgets
PAPER_RULES_low := --evaluations 800
PAPER_RULES_high := --evaluations 1500

.PHONY: install test test-long all pipeline bench clean traces golden paper partners sweep sweep-partners compare lock docs

# a command that fails (a bar not met) must not leave its target looking up to date
.DELETE_ON_ERROR:

REPORT := $(ART)/report/index.html

# each experiment's robots (evolved on its one trace, and both baselines) played against its
# partner sets: the training traces and the held-out ones (README, "Partners")
SETS := train held-out
GENERALISATION := $(foreach t,low high,$(foreach s,$(SETS),$(foreach r,evolved straight wave,\
	$(ART)/partners-$(t)-$(s)-$(r).h5)))

PARTNER_REPLAYS_low := $(foreach s,$(SETS),$(ART)/partners-low-$(s)-evolved-partners.h5)
PARTNER_REPLAYS_high := $(foreach s,$(SETS),$(ART)/partners-high-$(s)-evolved-partners.h5)

# the pipeline, JOBS targets at once: the replays, the report and the pretraining run on one
# core each, and beside an evolution (or each other) they use the core it leaves. Every result
# is the same on any JOBS (each target's randomness is its own; an evolution's does not depend
# on its workers or their load)
JOBS ?= 2
all: install
	$(MAKE) --no-print-directory -j$(JOBS) pipeline

pipeline: $(NETS) $(BASELINE_REPLAYS) $(EVOLVED) $(EVOLVED_REPLAYS) $(NOBALL_REPLAYS) \
	$(GENERALISATION) $(ART)/evolved-low-partners.h5 $(ART)/evolved-high-partners.h5 \
	$(PARTNER_REPLAYS_low) $(PARTNER_REPLAYS_high) $(REPORT)

# the pretrained nets, one file each (each net has its own random stream: same as `all`).
# The install is an order-only prerequisite: a reinstall (a new lock) does not retrain them,
# which would give them new sha256s and refuse every run left to resume against the old ones
$(NETS): $(ART)/%.h5: | $(STAMP)
	$(ANC) pretrain $* --seed $(SEED) --out-dir $(ART)

# evolution checkpoints into $@.run (kept if interrupted: the next make resumes it), and the
# result takes the real name only when the run is complete
$(EVOLVED): $(ART)/evolved-%.h5: traces/%.h5 $(NETS)
	$(ANC) evolve --trace $< --weights-dir $(ART) --preset $(PRESET_$*) $(EVOLVE_EXTRA) \
		--seed $(SEED) --workers $(WORKERS) --resume --out $@.run
	mv $@.run $@

$(EVOLVED_REPLAYS): $(ART)/replay-%.h5: $(ART)/evolved-%.h5
	$(ANC) replay $< --draws $(DRAWS) --out $@ --gif $(ART)/replay-$*.gif

# the evolved robots with no ball in reach: the default mode on its own
$(NOBALL_REPLAYS): $(ART)/replay-%-noball.h5: $(ART)/evolved-%.h5
	$(ANC) replay $< --no-ball --out $@

# report.md, index.html and the figures from everything above
$(REPORT): $(NETS) $(BASELINE_REPLAYS) $(EVOLVED) $(EVOLVED_REPLAYS) $(NOBALL_REPLAYS) \
		$(GENERALISATION) $(PARTNER_REPLAYS_low) $(PARTNER_REPLAYS_high)
	$(ANC) report $(ART) --out $(ART)/report

# (a set's traces are prerequisites: a trace added to a folder remakes its replays)
.SECONDEXPANSION:
SET_TRACES = $$$$(wildcard traces/$(1)/$$$$*/*.h5)
define partner_rules
$(ART)/partners-$(1)-%-evolved.h5: $(ART)/evolved-$(1).h5 $(SET_TRACES)
	$(ANC) replay $$< --trace traces/$(1)/$$* --draws 2 --quiet --out $$@
$(ART)/partners-$(1)-%-straight.h5: $(STAMP) $(SET_TRACES)
	$(ANC) replay --baseline straight --trace traces/$(1)/$$* --quiet --out $$@
$(ART)/partners-$(1)-%-wave.h5: $(STAMP) $(SET_TRACES)
	$(ANC) replay --baseline wave --trace traces/$(1)/$$* --quiet --out $$@
endef
$(foreach t,low high,$(eval $(call partner_rules,$(t))))

# partner-pool robots: each mutant plays every training trace of its experiment, with the
# touch gene and the latch, the presence weight (the initiator gene) starting at 0, so the
# wave starts on the touch of the release, the touch gene's and W3's steps widening while the
# climber stalls, a win's effort gain to 1 cm, and a climb that has won no game after 150
# mutants started again, and a run ended once its parent scores the most any robot can (every
# game won standing straight: the busy partners' robot, long before its 400 mutants), four
# mutants a generation (a (1+4) climber: docs/partners.md, "(1+4): make all's partner runs";
# anc evolve --preset partners). The training sets hold 8 bots and 4 games played by hand.
# `make all` makes both (up to 400 mutants each on two cores, their mutants raced); `make
# partners` makes just them
PARTNER_RUNS := $(ART)/evolved-low-partners.h5 $(ART)/evolved-high-partners.h5
partners: $(PARTNER_RUNS) $(PARTNER_REPLAYS_low) $(PARTNER_REPLAYS_high)

$(PARTNER_RUNS): $(ART)/evolved-%-partners.h5: $(NETS) $$(wildcard traces/$$*/train/*.h5)
	$(ANC) evolve --trace traces/$*/train --weights-dir $(ART) --preset partners \
		$(EVOLVE_EXTRA) --seed $(SEED) --workers $(WORKERS) --resume --out $@.run
	mv $@.run $@

define partner_robot_rules
$(ART)/partners-$(1)-%-evolved-partners.h5: $(ART)/evolved-$(1)-partners.h5 $(SET_TRACES)
	$(ANC) replay $$< --trace traces/$(1)/$$* --draws 2 --quiet --out $$@
endef
$(foreach t,low high,$(eval $(call partner_robot_rules,$(t))))

# the paper's budgets: hours on two cores (each run resumes if interrupted)
paper: install
	$(MAKE) ART=$(ART)/paper PRESET_low=paper-low PRESET_high=paper-high \
		$(foreach t,low high,$(ART)/paper/evolved-$(t).h5 $(ART)/paper/replay-$(t).h5 \
		$(ART)/paper/replay-$(t)-noball.h5)
	$(ANC) report $(ART)/paper --out $(ART)/paper/report

# both experiments over 10 seeds, with make all's climber and with the paper's rules (no
# price on bending, the ball's centre as h_f, SPEC's 192 genes: the ablation), each best also
# played against its held-out partners; then the statistics over the seeds (README,
# "Sweeps"). Local processes by default; SCHEDULER=tcp://host:8786 (or a scheduler file)
# sends the games to a Dask cluster. Interrupted, it resumes where it stopped
SWEEP ?= sweeps
SWEEP_SEEDS ?= 0-9
SCHEDULER ?=
SWEEP_ON = $(if $(SCHEDULER),--scheduler $(SCHEDULER),--workers $(WORKERS))
PAPER_RULES_high := --evaluations 1500
sweep: install $(NETS)
	$(foreach t,low high,$(ANC) sweep --seeds $(SWEEP_SEEDS) --trace traces/$(t).h5 \
		--weights-dir $(ART) --preset $(t) --held-out traces/$(t)/held-out \
		$(SWEEP_ON) --out-dir $(SWEEP)/climber/$(t) &&) true
	$(foreach t,low high,$(ANC) sweep --seeds $(SWEEP_SEEDS) --trace traces/$(t).h5 \
		--weights-dir $(ART) $(PAPER_RULES_$(t)) \
		--held-out traces/$(t)/held-out $(SWEEP_ON) --out-dir $(SWEEP)/paper-rules/$(t) &&) true
	$(ANC) report $(SWEEP) --out $(SWEEP)/report

# the partner experiments over the sweep's seeds: make all's two partner-pool runs, each best
# played against its held-out partners, then the statistics (README, "Partners": experiment 1
# judged on the partners never met, and each robot by the 80 % bar)
sweep-partners: install $(NETS)
	$(foreach t,low high,$(ANC) sweep --seeds $(SWEEP_SEEDS) --trace traces/$(t)/train \
		--weights-dir $(ART) --preset partners --held-out traces/$(t)/held-out $(SWEEP_ON) \
		--out-dir $(SWEEP)/partners/$(t) &&) true
	$(ANC) report $(SWEEP) --out $(SWEEP)/report

# the optimisers compared on the low experiment over the sweep's seeds: the paper's (1+1)
# climber, (1+4), and CMA-ES (pycma's default population, 19), each with make all's scoring
# and budget; then the statistics, with each pair's tests (README, "CMA-ES")
STRATEGY_hill := --children 1
STRATEGY_hill-children-4 := --children 4
STRATEGY_cma := --strategy cma
compare: install $(NETS)
	$(foreach s,hill hill-children-4 cma,$(ANC) sweep --seeds $(SWEEP_SEEDS) \
		--trace traces/low.h5 --weights-dir $(ART) --preset low $(STRATEGY_$(s)) \
		--held-out traces/low/held-out $(SWEEP_ON) --out-dir $(SWEEP)/strategies/$(s) &&) true
	$(ANC) report $(SWEEP)/strategies --out $(SWEEP)/strategies/report

# the golden weights the tests compare against (remake only on purpose, and say why)
golden: install
	$(ANC) pretrain all --seed 0 --out-dir tests/golden
	$(BIN)/python tests/golden_trajectory.py

# the shipped human traces (committed; `make traces` remakes them from the bots), and the
# partner sets: for each experiment a training set that evolution reads and a held-out set it
# never does, bots of a person's spread of habits, 20 s each: passive ones (--habits wide) for
# low, busy ones who lift the ball themselves (--habits busy) for high. Seeds: low 101-108 and
# 151-166, high 201-208 and 251-266 (README, "Partners")
PARTNER_SEEDS_low_train := 101 102 103 104 105 106 107 108
PARTNER_SEEDS_low_held-out := $(shell seq 151 166)
PARTNER_SEEDS_high_train := 201 202 203 204 205 206 207 208
PARTNER_SEEDS_high_held-out := $(shell seq 251 266)
HABITS_low := wide
HABITS_high := busy

traces: install
	$(ANC) record --bot low --seed 1 --seconds 20 --out traces/low.h5
	$(ANC) record --bot high --seed 1 --seconds 20 --out traces/high.h5
	$(foreach t,low high,$(foreach set,train held-out,$(foreach s,$(PARTNER_SEEDS_$(t)_$(set)),\
		$(ANC) record --bot $(t) --habits $(HABITS_$(t)) --seed $(s) --seconds 20 --quiet \
			--out traces/$(t)/$(set)/bot-$(s).h5 &&)))true

$(ART)/replay-%-straight.h5: traces/%.h5 $(STAMP)
	$(ANC) replay --trace $< --baseline straight --out $@

$(ART)/replay-%-wave.h5: traces/%.h5 $(STAMP)
	$(ANC) replay --trace $< --baseline wave --out $@

install: $(STAMP)

# every locked file, hash-checked (a file that is not the locked one is refused), then the
# package itself on top of them with nothing more (its build compiles the C kernels,
# setup.py); pip check: the set is complete
$(STAMP): pyproject.toml setup.py $(wildcard anc_cli/*.c anc_cli/*.h anc_cli/*/*.c) constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --disable-pip-version-check --require-hashes --no-deps \
		-r constraints.txt
	$(BIN)/python -m pip install -q --disable-pip-version-check --no-deps -e .
	$(BIN)/python -m pip check
	touch $@

# re-resolve pyproject.toml's ranges in a fresh venv and pin what they give (newer numpy,
# scipy or pymunk may change bits: run `make golden` and the tests after it, and say why)
# scripts/lock.py writes each pin with the sha256 of the file pip picks on this kind of machine
lock:
	rm -rf .lock-venv && $(PYTHON) -m venv .lock-venv
	.lock-venv/bin/python -m pip install -q --disable-pip-version-check -e '.[dev]'
	.lock-venv/bin/python -m pip freeze --exclude-editable > .lock-venv/pins.txt
	.lock-venv/bin/python -m pip install -q --disable-pip-version-check --dry-run \
		--ignore-installed --no-deps -r .lock-venv/pins.txt --report .lock-venv/report.json
	$(PYTHON) scripts/lock.py .lock-venv/report.json constraints.txt > constraints.new
	mv constraints.new constraints.txt && rm -rf .lock-venv

# the tests on every core (pytest-xdist; a test that starts processes of its own still gets them)
test: install
	$(BIN)/ruff check anc_cli tests bench scripts
	$(BIN)/python -m pytest -q -n auto --dist worksteal

# the long runs' artefacts stay in .test-long/ (pytest empties it when the next such run
# starts), to be read after with anc replay, anc report or scripts/still_switches.py; each
# test's figures (what it prints) are shown after the run (-rA)
test-long: install
	ANC_LONG=1 $(BIN)/python -m pytest -q -rA -m long --basetemp=.test-long

# the documentation site from docs/ (mkdocs with the Material theme, the API reference from
# the docstrings by mkdocstrings), offline, every warning an error -> site/index.html
docs: install
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

bench: install
	@for b in bench/*.py; do [ -e "$$b" ] || continue; echo "== $$b"; $(BIN)/python "$$b"; done

clean:
	find $(ART) -mindepth 1 ! -name README.md -delete
