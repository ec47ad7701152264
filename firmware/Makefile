# The robot firmware: build for the ATmega328P, flash, test on the host,
# fuzz the frame parser, run in simavr. See README.md.
#
#   make                       board firmware + simavr firmware + bridge, with flash/RAM use
#   make upload PORT=/dev/ttyUSB0
#   make host-test             unit tests under AddressSanitizer + UBSan
#   make fuzz FUZZ_TIME=30     libFuzzer on the frame parser and the command core
#   make sim                   run the simulated-plant firmware in simavr on a pty
#   make size                  flash and RAM use of both firmware builds

BUILD      := build
SKETCH     := msslam_fw
FW_SRCS    := $(SKETCH)/protocol.cpp $(SKETCH)/motion.cpp $(SKETCH)/sensors.cpp \
              $(SKETCH)/robot.cpp $(SKETCH)/sim_plant.cpp
FW_HDRS    := $(wildcard $(SKETCH)/*.h)
BOARD_ELF  := $(BUILD)/uno/msslam_fw.elf
SIM_ELF    := $(BUILD)/sim/msslam_fw.elf
BRIDGE     := $(BUILD)/msslam-simavr
PORT       ?= /dev/ttyUSB0
FUZZ_TIME  ?= 30
PYTHON     ?= python3
CXX        ?= g++
CLANGXX    ?= clang++
# libsimavr (Debian libsimavr-dev); its .pc file needs libelf-dev only to link statically
SIMAVR_CFLAGS ?= -I/usr/include/simavr
SIMAVR_LIBS   ?= -lsimavr
SANITIZE   := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
FLASH_MAX  := 32768
RAM_MAX    := 2048

.PHONY: all firmware sim-firmware bridge size upload host-test fuzz sim clean

all: firmware sim-firmware bridge size

# arduino-mk compiles every source of the sketch folder; the two builds
# differ only in the plant (real pins, or simulated for simavr).
firmware: $(BOARD_ELF)
$(BOARD_ELF): $(SKETCH)/msslam_fw.ino $(FW_SRCS) $(FW_HDRS) $(SKETCH)/Makefile
	@mkdir -p $(BUILD)
	$(MAKE) -s -C $(SKETCH) OBJDIR=../$(BUILD)/uno >$(BUILD)/uno.log 2>&1 || { cat $(BUILD)/uno.log; exit 1; }

sim-firmware: $(SIM_ELF)
$(SIM_ELF): $(SKETCH)/msslam_fw.ino $(FW_SRCS) $(FW_HDRS) $(SKETCH)/Makefile
	@mkdir -p $(BUILD)
	$(MAKE) -s -C $(SKETCH) OBJDIR=../$(BUILD)/sim EXTRA_CPPFLAGS=-DMSSLAM_SIM_PLANT=1 >$(BUILD)/sim.log 2>&1 || { cat $(BUILD)/sim.log; exit 1; }

# Flash = .text + .data (the initial values of .data live in flash too);
# RAM = .data + .bss, before the stack. Against the ATmega328P's 32 KB / 2 KB.
size: $(BOARD_ELF) $(SIM_ELF)
	@for elf in $(BOARD_ELF) $(SIM_ELF); do \
	  avr-size -A $$elf | awk -v elf=$$elf -v fmax=$(FLASH_MAX) -v rmax=$(RAM_MAX) \
	    '$$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} \
	     END{printf "%s: flash %d of %d bytes (%.1f%%), RAM %d of %d bytes (%.1f%%)\n", \
	         elf, t+d, fmax, 100*(t+d)/fmax, d+b, rmax, 100*(d+b)/rmax}'; \
	done

upload: $(BOARD_ELF)
	$(MAKE) -C $(SKETCH) OBJDIR=../$(BUILD)/uno PORT=$(PORT) upload

# ------------------------------------------------------------------ host tests
# The shared protocol vectors become a C++ header at build time.
$(BUILD)/test/vectors.inc: protocol/vectors.json test/gen_vectors.py
	@mkdir -p $(dir $@)
	$(PYTHON) test/gen_vectors.py $< $@

$(BUILD)/test/host_tests: $(FW_SRCS) $(FW_HDRS) $(wildcard test/*.cpp test/*.h) $(BUILD)/test/vectors.inc
	$(CXX) -std=c++17 -O1 -g -Wall -Wextra -Werror $(SANITIZE) -I$(SKETCH) -Itest -I$(BUILD)/test \
	  $(FW_SRCS) test/*.cpp -o $@ -lm

host-test: $(BUILD)/test/host_tests
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 $<

# ------------------------------------------------------------------ fuzzing
$(BUILD)/fuzz/fuzz_frame: $(FW_SRCS) $(FW_HDRS) fuzz/fuzz_frame.cpp
	@mkdir -p $(dir $@)
	$(CLANGXX) -std=c++17 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all \
	  -I$(SKETCH) $(FW_SRCS) fuzz/fuzz_frame.cpp -o $@

$(BUILD)/fuzz/seeds.stamp: protocol/vectors.json fuzz/make_seeds.py
	@mkdir -p $(BUILD)/fuzz/seeds
	$(PYTHON) fuzz/make_seeds.py $< $(BUILD)/fuzz/seeds
	@touch $@

fuzz: $(BUILD)/fuzz/fuzz_frame $(BUILD)/fuzz/seeds.stamp
	@mkdir -p $(BUILD)/fuzz/corpus $(BUILD)/fuzz/crashes
	$< -max_total_time=$(FUZZ_TIME) -max_len=512 -print_final_stats=1 \
	  -artifact_prefix=$(BUILD)/fuzz/crashes/ $(BUILD)/fuzz/corpus $(BUILD)/fuzz/seeds

# ------------------------------------------------------------------ simavr
$(BRIDGE): sim/msslam_simavr.c
	@mkdir -p $(dir $@)
	$(CC) -std=gnu11 -O2 -Wall -Wextra $(SIMAVR_CFLAGS) $< -o $@ $(SIMAVR_LIBS)

bridge: $(BRIDGE)

sim: $(SIM_ELF) $(BRIDGE)
	$(BRIDGE) $(SIM_ELF)

clean:
	rm -rf $(BUILD)
