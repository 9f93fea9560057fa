# The C example controllers: `make` (after cargo build --release -p crane-controller-ffi).
# Programs: $(BUILD)/crane-c-loop (explicit loop) and $(BUILD)/crane-c-firmware
# (firmware-style: control_step only, crane_run does the loop). See crane-hil.mk for the
# variables (BUILD, LINK=static, CRANE_LIB_DIR).
.DEFAULT_GOAL := all
include ../crane-hil.mk

CC     ?= cc
CFLAGS ?= -O2 -g
ALL_CFLAGS = -std=c99 $(CRANE_WARN) $(CRANE_CPPFLAGS) $(CFLAGS)
SHARED = $(BUILD)/c/controller.o $(BUILD)/c/args.o

.PHONY: all clean
all: $(BUILD)/crane-c-loop $(BUILD)/crane-c-firmware

$(BUILD)/c/%.o: %.c controller.h args.h $(CRANE_INCLUDE)/crane_hil.h
	@mkdir -p $(dir $@)
	$(CC) $(ALL_CFLAGS) -c $< -o $@

$(BUILD)/crane-c-loop: $(BUILD)/c/explicit_loop.o $(SHARED) $(CRANE_LIB_FILE)
	$(CC) $(LDFLAGS) -o $@ $(BUILD)/c/explicit_loop.o $(SHARED) $(CRANE_LIBS)

$(BUILD)/crane-c-firmware: $(BUILD)/c/firmware.o $(SHARED) $(CRANE_LIB_FILE)
	$(CC) $(LDFLAGS) -o $@ $(BUILD)/c/firmware.o $(SHARED) $(CRANE_LIBS)

clean:
	rm -rf $(BUILD)/c $(BUILD)/crane-c-loop $(BUILD)/crane-c-firmware
