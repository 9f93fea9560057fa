# Paths and link flags of a C or C++ program using libcrane_hil, shared by examples/c and
# examples/cpp. Build the library first: cargo build --release -p crane-controller-ffi
#
#   CRANE_LIB_DIR  directory of libcrane_hil.so / .a   (default: <repo>/target/release)
#   CRANE_INCLUDE  directory of crane_hil.h             (default: <repo>/controller-sdk/ffi/include)
#   BUILD          where the programs go                (default: <repo>/target/examples)
#   LINK           shared (rpath to CRANE_LIB_DIR) or static (libcrane_hil.a)

CRANE_ROOT    := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))..)
CRANE_LIB_DIR ?= $(CRANE_ROOT)/target/release
CRANE_INCLUDE ?= $(CRANE_ROOT)/controller-sdk/ffi/include
BUILD         ?= $(CRANE_ROOT)/target/examples
LINK          ?= shared

# The same floating-point expressions as the Rust side: no fused multiply-add.
CRANE_CPPFLAGS := -I$(CRANE_INCLUDE)
CRANE_WARN     := -Wall -Wextra -Werror -pedantic -ffp-contract=off

ifeq ($(LINK),static)
# `cargo rustc -p crane-controller-ffi --lib --crate-type staticlib -- --print native-static-libs`
CRANE_LIBS := $(CRANE_LIB_DIR)/libcrane_hil.a -lgcc_s -lutil -lrt -lpthread -lm -ldl -lc
CRANE_LIB_FILE := $(CRANE_LIB_DIR)/libcrane_hil.a
else ifeq ($(LINK),shared)
CRANE_LIBS := -L$(CRANE_LIB_DIR) -lcrane_hil -Wl,-rpath,$(abspath $(CRANE_LIB_DIR)) -lm
CRANE_LIB_FILE := $(CRANE_LIB_DIR)/libcrane_hil.so
else
$(error LINK is shared or static, not "$(LINK)")
endif

$(CRANE_LIB_FILE):
	@echo "$@ is missing: build it with cargo build --release -p crane-controller-ffi" >&2
	@false
