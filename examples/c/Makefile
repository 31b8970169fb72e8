# The arm under gravity-compensated PD on the code-generated dynamics (see arm_pd.c).
#
#   make            generate the dynamics (pcs-sym codegen, cached) and build build/arm_pd
#   make run        build and run it (1 s of simulated time)
#   make static     compile the generated C file into the program instead of linking the .so
#
# PCS_SYM: the pcs-sym command; CONFIG: a robot TOML (default: the paper's arm).

PCS_SYM ?= pcs-sym
CC ?= gcc
CFLAGS ?= -O2 -Wall
BUILD ?= build
CONFIG ?=

GEN := $(BUILD)/pcs_dynamics.c $(BUILD)/pcs_dynamics.h $(BUILD)/pcs_dynamics.so

all: $(BUILD)/arm_pd

$(GEN):
	mkdir -p $(BUILD)
	$(PCS_SYM) codegen --out $(BUILD) --no-bench --json $(if $(CONFIG),--config $(CONFIG)) > $(BUILD)/.codegen.json.tmp
	mv -f $(BUILD)/.codegen.json.tmp $(BUILD)/codegen.json

$(BUILD)/arm_pd: arm_pd.c $(GEN)
	$(CC) $(CFLAGS) -I$(BUILD) -o $@ arm_pd.c $(BUILD)/pcs_dynamics.so -Wl,-rpath,'$$ORIGIN' -lm -pthread

static: arm_pd.c $(GEN)
	$(CC) $(CFLAGS) -I$(BUILD) -o $(BUILD)/arm_pd_static arm_pd.c $(BUILD)/pcs_dynamics.c -lm -pthread

run: $(BUILD)/arm_pd
	$(BUILD)/arm_pd

clean:
	rm -rf $(BUILD)

.PHONY: all run static clean
