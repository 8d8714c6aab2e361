# radpano — the two commands (`make run`, `make test`) do all set-up themselves.
# Set-up steps are stamp files: a second run with nothing to do is fast.

PYTHON  ?= python3
CC      ?= cc
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
SMK     := $(VENV)/bin/snakemake
CORES   ?= 2

.PHONY: run test tools asan bench clean libtiff setup help hard

help:
	@echo "make run    set up, build the C tools, snakemake --cores $(CORES) all (office scene)"
	@echo "make test   set up, build the C tools (+ sanitizer build), run the whole test suite"
	@echo "make tools  build the C tools into build/bin/"
	@echo "make bench  benchmarks beside Radiance's own tools (see docs/BENCHMARKS.md)"
	@echo "make hard   the workflow on the hard-case scenes (scenes/hard/) at a small size"
	@echo "make clean  remove build/, results/ and .snakemake/ (keeps .venv/)"

$(STAMP): requirements.txt
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	@touch $@

libtiff:
	@sh bin/ensure-libtiff

setup: $(STAMP) libtiff

tools: libtiff
	$(MAKE) -C tools

asan: libtiff
	$(MAKE) -C tools asan

run: setup tools
	$(SMK) --cores $(CORES) all

test: setup tools asan
	$(VPY) -m pytest -q tests

hard: setup tools
	$(VPY) bin/run_hard.py

bench: setup tools build/bin/maxrss
	$(VPY) bench/run.py

build/bin/maxrss: bench/maxrss.c
	@mkdir -p build/bin
	$(CC) -O2 -Wall -Wextra -Werror -o $@ $<

clean:
	$(MAKE) -C tools clean
	rm -rf results .snakemake

# Fuzzing (clang + libFuzzer, fuzz/README.md): build every harness, run each for
# FUZZ_SECONDS on its corpus in fuzz/corpus/<harness>/; a crash stops it (fuzz/artifacts/).
# FUZZ_NEW=dir: new inputs go to dir/<harness>/ and the committed corpus is only read (CI).
FUZZ_SECONDS ?= 60
FUZZ_NEW ?=
.PHONY: fuzz fuzz-build clang
clang:
	@bin/ensure-clang
fuzz-build: libtiff clang
	$(MAKE) -C fuzz all
fuzz: fuzz-build
	$(MAKE) -C fuzz run FUZZ_SECONDS=$(FUZZ_SECONDS) FUZZ_NEW=$(abspath $(FUZZ_NEW))
