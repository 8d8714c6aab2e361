# radpano fuzz harnesses (libFuzzer). Built with clang; run from the top level:
#   make fuzz FUZZ_SECONDS=60        build every harness, run each for that long
# Each harness runs on its corpus in corpus/<harness>/ (new inputs it finds are added
# there); crashes go to artifacts/ (and should become regressions/ + a test).
CLANG   ?= clang
FFLAGS  := -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
           -fno-omit-frame-pointer -ffp-contract=off -D_GNU_SOURCE -I../tools
TOP     := ..
OUT     := $(TOP)/build/fuzz
HARNESSES := fuzz_rgbe fuzz_eqrays fuzz_gaussfilt fuzz_devtone fuzz_hdrstack fuzz_aastore fuzz_pixadd
FUZZ_SECONDS ?= 60
# FUZZ_NEW=dir (absolute): new inputs go to dir/<harness>/, corpus/ is only read
FUZZ_NEW ?=
# -close_fd_mask=3: the tools' own stdout/stderr messages are not printed (sanitizer
# reports still are); -timeout: a unit slower than this is a finding
FUZZ_FLAGS ?= -timeout=20 -rss_limit_mb=2048 -close_fd_mask=3 -print_final_stats=1

.PHONY: all run clean-artifacts
all: $(addprefix $(OUT)/,$(HARNESSES))

$(OUT)/fuzz_rgbe: fuzz_rgbe.c ../tools/pic/rgbe.c ../tools/pic/rgbe.h ../tools/common/errlen.h
	@mkdir -p $(OUT)
	$(CLANG) $(FFLAGS) -o $@ fuzz_rgbe.c ../tools/pic/rgbe.c -lm

# The tool harnesses call the tools' library (every tools/<part>/*.c, tools/cmd/ aside),
# built here with the fuzzer's instrumentation into one archive; each harness links what
# it uses (fuzzinput.h splits the input). A command's extra libraries: LIBS_<tool>.
LIBSRC  := $(filter-out ../tools/cmd/%,$(wildcard ../tools/*/*.c))
LIBOBJ  := $(patsubst ../tools/%.c,$(OUT)/obj/%.o,$(LIBSRC))
FUZZLIB := $(OUT)/libradpano-fuzz.a

$(OUT)/obj/%.o: ../tools/%.c $(wildcard ../tools/*/*.h) Makefile
	@mkdir -p $(dir $@)
	$(CLANG) $(FFLAGS) -c -o $@ $<

$(FUZZLIB): $(LIBOBJ)
	rm -f $@
	$(AR) rcs $@ $^

$(OUT)/fuzz_%: fuzz_%.c fuzzinput.h $(FUZZLIB)
	@mkdir -p $(OUT)
	$(CLANG) $(FFLAGS) -o $@ $< $(FUZZLIB) -lm $(LIBS_$*)
LIBS_devtone := -ltiff -lpthread

# Each harness is its own target (run-<harness>), so `make -j2 run` fuzzes two at a time,
# each for its full FUZZ_SECONDS; libFuzzer's output goes to $(OUT)/logs/<harness>.log,
# its final stats line is printed, and the log's tail where it finds a crash.
run: $(addprefix run-,$(HARNESSES))
run-%: $(OUT)/% | all
	@mkdir -p artifacts corpus/$* $(OUT)/logs
	@new=; if [ -n "$(FUZZ_NEW)" ]; then new=$(FUZZ_NEW)/$*; mkdir -p $$new; fi; \
	  log=$(OUT)/logs/$*.log; echo "== $*: $(FUZZ_SECONDS) s (log: $$log)"; \
	  if $(OUT)/$* $(FUZZ_FLAGS) -max_total_time=$(FUZZ_SECONDS) \
	    -artifact_prefix=artifacts/$*- $$(test -f dict/$*.dict && echo -dict=dict/$*.dict) \
	    $$new corpus/$* > $$log 2>&1; then \
	    echo "== $*: done, $$(grep -h 'stat::number_of_executed_units' $$log | tr -s ' ')"; \
	  else echo "== $*: FAILED (exit $$?), the end of $$log:"; tail -n 60 $$log; exit 1; fi
