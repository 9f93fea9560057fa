# The C++17 example controller: `make` (after cargo build --release -p crane-controller-ffi).
# Program: $(BUILD)/crane-cpp-foc. See ../crane-hil.mk for the variables (BUILD, LINK=static,
# CRANE_LIB_DIR).
.DEFAULT_GOAL := all
include ../crane-hil.mk

CXX      ?= c++
CXXFLAGS ?= -O2 -g
ALL_CXXFLAGS = -std=c++17 $(CRANE_WARN) $(CRANE_CPPFLAGS) $(CXXFLAGS)
OBJS = $(BUILD)/cpp/foc_controller.o $(BUILD)/cpp/foc.o

.PHONY: all clean
all: $(BUILD)/crane-cpp-foc

$(BUILD)/cpp/%.o: %.cpp foc.hpp crane_hil.hpp $(CRANE_INCLUDE)/crane_hil.h
	@mkdir -p $(dir $@)
	$(CXX) $(ALL_CXXFLAGS) -c $< -o $@

$(BUILD)/crane-cpp-foc: $(OBJS) $(CRANE_LIB_FILE)
	$(CXX) $(LDFLAGS) -o $@ $(OBJS) $(CRANE_LIBS)

clean:
	rm -rf $(BUILD)/cpp $(BUILD)/crane-cpp-foc
