# radpano fuzz harnesses (libFuzzer). Built with clang; run from the top level:
#   make fuzz FUZZ_SECONDS=60        build every harness, run each for that long
# Each harness runs on its corpus in corpus/<harness>/ (new inputs it finds are added
# there); crashes go to artifacts/ (and should become regressions/ + a test).
CLANG   ?= clang
FFLAGS  := -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
           -fno-omit-frame-pointer -ffp-contract=off -D_GNU_SOURCE -I../tools
TOP     := ..
OUT     := $(TOP)/build/fuzz
HARNESSES := fuzz_rgbe fuzz_eqrays fuzz_gaussfilt fuzz_devtone fuzz_hdrstack
FUZZ_SECONDS ?= 60
# FUZZ_NEW=dir (absolute): new inputs go to dir/<harness>/, corpus/ is only read
FUZZ_NEW ?=
# -close_fd_mask=3: the tools' own stdout/stderr messages are not printed (sanitizer
# reports still are); -timeout: a unit slower than this is a finding
FUZZ_FLAGS ?= -timeout=20 -rss_limit_mb=2048 -close_fd_mask=3 -print_final_stats=1

.PHONY: all run clean-artifacts
all: $(addprefix $(OUT)/,$(HARNESSES))

$(OUT)/fuzz_rgbe: fuzz_rgbe.c ../tools/rgbe.c ../tools/rgbe.h
	@mkdir -p $(OUT)
	$(CLANG) $(FFLAGS) -o $@ fuzz_rgbe.c ../tools/rgbe.c -lm

# the tool harnesses #include the tool's .c (its static parser and all), main renamed
$(OUT)/fuzz_%: fuzz_%.c toolmain.h ../tools/%.c ../tools/rgbe.c ../tools/rgbe.h ../tools/cli.c ../tools/cli.h
	@mkdir -p $(OUT)
	$(CLANG) $(FFLAGS) -o $@ $< -lm $(LIBS_$*)

# fuzz_devtone calls devtone's library (these sources of tools/), not its main
DEVTONE_SRC := $(addprefix ../tools/,cli.c rgbe.c colour.c devtone_options.c devtone_run.c \
                 fasttab.c histadj.c normtiff_fixed.c picstore.c tiffout.c toneengine.c \
                 tonekernel.c tonepass.c)
$(OUT)/fuzz_devtone: fuzz_devtone.c $(DEVTONE_SRC) $(wildcard ../tools/*.h)
	@mkdir -p $(OUT)
	$(CLANG) $(FFLAGS) -o $@ fuzz_devtone.c $(DEVTONE_SRC) -lm -ltiff -lpthread

run: all
	@mkdir -p artifacts
	@for h in $(HARNESSES); do \
	  mkdir -p corpus/$$h; \
	  echo "== $$h: $(FUZZ_SECONDS) s"; \
	  new=; if [ -n "$(FUZZ_NEW)" ]; then new=$(FUZZ_NEW)/$$h; mkdir -p $$new; fi; \
	  $(OUT)/$$h $(FUZZ_FLAGS) -max_total_time=$(FUZZ_SECONDS) \
	    -artifact_prefix=artifacts/$$h- $$(test -f dict/$$h.dict && echo -dict=dict/$$h.dict) $$new corpus/$$h || exit 1; \
	done
