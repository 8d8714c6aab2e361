# radpano C tools. Flat: one target per tool, each linking the small RGBE library.
#   make          optimised tools in ../build/bin/
#   make asan     the same tools built with -fsanitize=address,undefined in ../build/asan/bin/
CC      ?= cc
CFLAGS  ?= -O2 -g
WARN    := -std=c11 -Wall -Wextra -Werror -pedantic -ffp-contract=off
CPPFLAGS += -D_POSIX_C_SOURCE=200809L
LDLIBS  := -lm
# float-cast-overflow: not part of GCC's "undefined" (a float → int conversion out of range)
SANFLAGS := -O1 -g -fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer -fno-sanitize-recover=all

TOP     := ..
BIN     := $(TOP)/build/bin
ASANBIN := $(TOP)/build/asan/bin
# every .c file but the library is a tool; a tool's extra libraries go in EXTRA_LIBS_<tool>
TOOLS   := $(filter-out rgbe,$(basename $(wildcard *.c)))
EXTRA_LIBS_devtone := -ltiff
LIBSRC  := rgbe.c
LIBHDR  := rgbe.h

.PHONY: all asan clean
all: $(addprefix $(BIN)/,$(TOOLS))
asan: $(addprefix $(ASANBIN)/,$(TOOLS))

$(BIN)/%: %.c $(LIBSRC) $(LIBHDR) Makefile
	@mkdir -p $(BIN)
	$(CC) $(CPPFLAGS) $(WARN) $(CFLAGS) -o $@ $< $(LIBSRC) $(LDLIBS) $(EXTRA_LIBS_$*)

$(ASANBIN)/%: %.c $(LIBSRC) $(LIBHDR) Makefile
	@mkdir -p $(ASANBIN)
	$(CC) $(CPPFLAGS) $(WARN) $(SANFLAGS) -o $@ $< $(LIBSRC) $(LDLIBS) $(EXTRA_LIBS_$*)

clean:
	rm -rf $(TOP)/build
