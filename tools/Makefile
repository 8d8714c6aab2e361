# radpano C tools: the nine commands (cmd/, one .c file each, the only files with a main
# and the only ones that exit) over a library in folders by part (every other .c file:
# common/ cli/ pic/ rays/ filter/ tone/ adaptive/; docs/DESIGN.md, "The C library").
# Includes name the part: #include "pic/rgbe.h", from this folder (-I.). The library is
# archived once per build kind; each command links what it uses.
#   make          optimised commands in ../build/bin/
#   make asan     the same commands built with -fsanitize=address,undefined in ../build/asan/bin/
CC      ?= cc
CFLAGS  ?= -O2 -g
WARN    := -std=c11 -Wall -Wextra -Werror -pedantic -ffp-contract=off
CPPFLAGS += -D_POSIX_C_SOURCE=200809L -I.
LDLIBS  := -lm
# float-cast-overflow: not part of GCC's "undefined" (a float → int conversion out of range)
SANFLAGS := -O1 -g -fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer -fno-sanitize-recover=all

TOP     := ..
BIN     := $(TOP)/build/bin
ASANBIN := $(TOP)/build/asan/bin
OBJ     := $(TOP)/build/obj
ASANOBJ := $(TOP)/build/asan/obj
TOOLS   := eqrays gaussfilt devtone hdrstack rgbecat aamark aasplat pixadd eq2fish
# a command's extra system libraries go in EXTRA_LIBS_<tool>
EXTRA_LIBS_devtone := -ltiff -lpthread
LIBSRC  := $(filter-out cmd/%,$(wildcard */*.c))
HDRS    := $(wildcard */*.h)
LIB     := $(OBJ)/libradpano.a
ASANLIB := $(ASANOBJ)/libradpano.a

.PHONY: all asan clean
.SECONDARY:
all: $(addprefix $(BIN)/,$(TOOLS))
asan: $(addprefix $(ASANBIN)/,$(TOOLS))

# objects keep their part's folder: build/obj/pic/rgbe.o
$(OBJ)/%.o: %.c $(HDRS) Makefile
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(WARN) $(CFLAGS) -c -o $@ $<

$(ASANOBJ)/%.o: %.c $(HDRS) Makefile
	@mkdir -p $(dir $@)
	$(CC) $(CPPFLAGS) $(WARN) $(SANFLAGS) -c -o $@ $<

$(LIB): $(addprefix $(OBJ)/,$(LIBSRC:.c=.o))
	rm -f $@
	$(AR) rcs $@ $^

$(ASANLIB): $(addprefix $(ASANOBJ)/,$(LIBSRC:.c=.o))
	rm -f $@
	$(AR) rcs $@ $^

$(BIN)/%: $(OBJ)/cmd/%.o $(LIB)
	@mkdir -p $(BIN)
	$(CC) $(CFLAGS) -o $@ $< $(LIB) $(LDLIBS) $(EXTRA_LIBS_$*)

$(ASANBIN)/%: $(ASANOBJ)/cmd/%.o $(ASANLIB)
	@mkdir -p $(ASANBIN)
	$(CC) $(SANFLAGS) -o $@ $< $(ASANLIB) $(LDLIBS) $(EXTRA_LIBS_$*)

clean:
	rm -rf $(TOP)/build
