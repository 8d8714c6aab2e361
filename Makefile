# radpano — the two commands (`make run`, `make test`) do all set-up themselves.
# Set-up steps are stamp files: a second run with nothing to do is fast.

PYTHON  ?= python3
CC      ?= cc
VENV    := .venv
VPY     := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
SMK     := $(VENV)/bin/snakemake
CORES   ?= 2

NPM_STAMP := viewer/node_modules/.installed
PORT    ?= 8017
VIEWDIR ?= results/office/viewer

.PHONY: run test test-fast tools asan bench clean libtiff setup help hard view npm chromium radiance radiance-if-available headset view-headset

help:
	@echo "make run    set up, build the C tools, snakemake --cores $(CORES) all (office scene)"
	@echo "make test   set up, build the C tools (+ sanitizer build), run the whole test suite"
	@echo "make test-fast  the same set-up, then the C tools' and Python units' tests (no workflow run)"
	@echo "make tools  build the C tools into build/bin/"
	@echo "make bench  benchmarks beside Radiance's own tools (see docs/BENCHMARKS.md)"
	@echo "make hard   the workflow on the hard-case scenes (scenes/hard/) at a small size"
	@echo "make view   the headset viewer (snakemake viewer), served on localhost:$(PORT) (LAN=1: HTTPS on the LAN)"
	@echo "make headset  the study picture at the device's full size (snakemake --cores $(CORES) headset; 5760 x 5760 for the Quest 2)"
	@echo "make view-headset  its viewer, served as make view serves the default one"
	@echo "make radiance  Radiance built from source into build/radiance/ (RADIANCE_SRC=dir|tarball; config radiance: source)"
	@echo "make clean  remove build/, results/ and .snakemake/ (keeps .venv/)"

$(STAMP): requirements.txt
	@test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	@touch $@

# the viewer's JavaScript libraries, exact versions from viewer/package-lock.json
$(NPM_STAMP): viewer/package.json viewer/package-lock.json
	@command -v npm >/dev/null 2>&1 || { echo "make: npm is missing: install Node.js and npm (Debian: sudo apt-get install nodejs npm)" >&2; exit 1; }
	cd viewer && npm ci --no-audit --no-fund --loglevel=error
	@touch $@

npm: $(NPM_STAMP)

libtiff:
	@sh bin/ensure-libtiff

chromium:
	@sh bin/ensure-chromium

setup: $(STAMP) libtiff $(NPM_STAMP)

tools: libtiff
	$(MAKE) -C tools

asan: libtiff
	$(MAKE) -C tools asan

run: setup tools radiance-if-available
	$(SMK) --cores $(CORES) all

# Both tiers run in two processes (pytest-xdist, a file per process at a time: each file's
# fixtures are made once); tests/conftest.py marks the tiers (workflow, browser, render).
PYTEST := $(VPY) -m pytest -q -n 2 --dist loadfile
test: setup tools asan chromium radiance-if-available
	$(PYTEST) tests

# The edit-test loop: the C tools against Radiance's own and the Python units, no Snakemake
# run, no browser, no long render (under 2 minutes).
test-fast: setup tools asan radiance-if-available
	$(PYTEST) -m "not workflow and not browser and not render" tests

# Radiance from source (radpano/radbuild.py): RADIANCE_SRC, else the rad6R0P2 archive in
# build/radiance-work/ (fetched from GitHub once); libtiff from source, static, with LogLuv exported.
# A stamp: nothing is rebuilt when nothing changed. make test builds it when a source is
# reachable (the tests of the built Radiance skip, saying so, when none is).
radiance: $(STAMP)
	$(VPY) bin/build-radiance --jobs $(CORES)

radiance-if-available: $(STAMP)
	@$(VPY) bin/build-radiance --jobs $(CORES) --if-available

view: setup tools
	$(SMK) --cores $(CORES) viewer
	$(VPY) bin/serve $(VIEWDIR) --port $(PORT) $(if $(LAN),--lan)

headset: setup tools radiance-if-available
	$(SMK) --cores $(CORES) headset

view-headset: headset
	$(VPY) bin/serve $(dir $(VIEWDIR))headset/viewer --port $(PORT) $(if $(LAN),--lan)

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
# harnesses fuzzed at once (each still for its FUZZ_SECONDS)
FUZZ_JOBS ?= 2
.PHONY: fuzz fuzz-build clang
clang:
	@bin/ensure-clang
fuzz-build: libtiff clang
	$(MAKE) -C fuzz all
fuzz: fuzz-build
	$(MAKE) -C fuzz -j$(FUZZ_JOBS) run FUZZ_SECONDS=$(FUZZ_SECONDS) FUZZ_NEW=$(abspath $(FUZZ_NEW))
