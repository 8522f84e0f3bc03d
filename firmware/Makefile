# Firmware image for the Arduino Nano / Uno (ATmega328P, 16 MHz) with Debian's gcc-avr, avr-libc
# and arduino-core-avr, using the flags PlatformIO's atmelavr platform uses (its
# builder/frameworks/arduino.py), and the host unit tests of the portable core.
#
#   make              build/robopatient.elf + .hex (Nano), prints flash and RAM use
#   make BOARD=uno    build/uno/robopatient.elf + .hex
#   make test         core unit tests with g++ and the address/UB sanitizers
#   make print-config sources and flags, for the check against platformio.ini

BOARD ?= nanoatmega328
ARDUINO_DIR ?= /usr/share/arduino/hardware/arduino/avr
VECTORS ?= ../tests/vectors/protocol.json
PYTHON ?= python3

# Budgets (bytes): half of the chip, so that the firmware has room to grow.
FLASH_BUDGET := 16384
RAM_BUDGET := 1024

MCU := atmega328p
F_CPU := 16000000L
ifeq ($(BOARD),nanoatmega328)
  BUILD := build
  VARIANT := eightanaloginputs
  BOARD_DEFINES := -DARDUINO_AVR_NANO
else ifeq ($(BOARD),uno)
  BUILD := build/uno
  VARIANT := standard
  BOARD_DEFINES := -DARDUINO_AVR_UNO
else
  $(error BOARD must be nanoatmega328 or uno)
endif

# Project flags: keep in step with build_flags in ../platformio.ini (a test compares them).
PROJECT_FLAGS := -DRP_HX711_RATE_HZ=80

CC := avr-gcc
CXX := avr-g++
AR := avr-gcc-ar
OBJCOPY := avr-objcopy
SIZE := avr-size

# PlatformIO atmelavr + framework-arduino-avr flags.
CCFLAGS := -Os -Wall -ffunction-sections -fdata-sections -flto -mmcu=$(MCU)
CFLAGS := -std=gnu11 -fno-fat-lto-objects
CXXFLAGS := -fno-exceptions -fno-threadsafe-statics -fpermissive -std=gnu++11
CPPDEFINES := -DF_CPU=$(F_CPU) -DARDUINO_ARCH_AVR -DARDUINO=10808 $(BOARD_DEFINES)
ASFLAGS := -x assembler-with-cpp $(CCFLAGS)
LINKFLAGS := -Os -mmcu=$(MCU) -Wl,--gc-sections -flto -fuse-linker-plugin
CORE_INC := -I$(ARDUINO_DIR)/cores/arduino -I$(ARDUINO_DIR)/variants/$(VARIANT)
# Our own sources are held to a stricter standard than the Arduino core.
OWN_WARN := -Wextra -Werror

SRC := $(sort $(wildcard src/*.cpp))
LIB_SRC := $(sort $(wildcard lib/rpcore/*.cpp))
CORE_C := $(sort $(wildcard $(ARDUINO_DIR)/cores/arduino/*.c))
# WString.cpp is left out: the firmware uses no Arduino String (no heap), and Debian's copy
# needs a DECIMAL_DIG that avr-gcc 5.4's float.h gives only to C. Leaving it out also turns any
# use of String into a link error.
CORE_CXX := $(sort $(filter-out %/WString.cpp,$(wildcard $(ARDUINO_DIR)/cores/arduino/*.cpp)))
CORE_S := $(sort $(wildcard $(ARDUINO_DIR)/cores/arduino/*.S))

OWN_OBJ := $(patsubst %.cpp,$(BUILD)/obj/%.o,$(SRC) $(LIB_SRC))
CORE_OBJ := $(patsubst $(ARDUINO_DIR)/cores/arduino/%,$(BUILD)/core/%.o,$(CORE_C) $(CORE_CXX) $(CORE_S))

ELF := $(BUILD)/robopatient.elf
HEX := $(BUILD)/robopatient.hex

.PHONY: all test print-config clean
all: $(HEX) $(BUILD)/size.txt
	@cat $(BUILD)/size.txt

$(BUILD)/obj/%.o: %.cpp $(wildcard lib/rpcore/*.h src/*.h) Makefile
	@mkdir -p $(dir $@)
	$(CXX) $(CCFLAGS) $(CXXFLAGS) $(OWN_WARN) $(CPPDEFINES) $(PROJECT_FLAGS) -Ilib/rpcore $(CORE_INC) -c $< -o $@

$(BUILD)/core/%.c.o: $(ARDUINO_DIR)/cores/arduino/%.c
	@mkdir -p $(dir $@)
	$(CC) $(CCFLAGS) $(CFLAGS) $(CPPDEFINES) $(CORE_INC) -c $< -o $@
$(BUILD)/core/%.cpp.o: $(ARDUINO_DIR)/cores/arduino/%.cpp
	@mkdir -p $(dir $@)
	$(CXX) $(CCFLAGS) $(CXXFLAGS) $(CPPDEFINES) $(CORE_INC) -c $< -o $@
$(BUILD)/core/%.S.o: $(ARDUINO_DIR)/cores/arduino/%.S
	@mkdir -p $(dir $@)
	$(CC) $(ASFLAGS) $(CPPDEFINES) $(CORE_INC) -c $< -o $@

# Like PlatformIO's FrameworkArduino library: an archive, so unused core objects stay out.
$(BUILD)/libFrameworkArduino.a: $(CORE_OBJ)
	@rm -f $@
	$(AR) rcs $@ $^

$(ELF): $(OWN_OBJ) $(BUILD)/libFrameworkArduino.a
	$(CXX) $(LINKFLAGS) -o $@ $(OWN_OBJ) $(BUILD)/libFrameworkArduino.a -lm

$(HEX): $(ELF)
	$(OBJCOPY) -O ihex -R .eeprom $< $@

# Flash = .text + .data (initial values live in flash); RAM = .data + .bss + .noinit.
$(BUILD)/size.txt: $(ELF)
	@$(SIZE) -A $< | awk -v fb=$(FLASH_BUDGET) -v rb=$(RAM_BUDGET) -v board=$(BOARD) '\
	  $$1==".text"{t=$$2} $$1==".data"{d=$$2} $$1==".bss"{b=$$2} $$1==".noinit"{n=$$2} \
	  END{f=t+d; r=d+b+n; \
	      printf "%s: flash %d bytes (budget %d, %.0f%%), static RAM %d bytes (budget %d, %.0f%%)\n", \
	             board, f, fb, 100*f/fb, r, rb, 100*r/rb; \
	      if (f>fb || r>rb) {print "over budget" > "/dev/stderr"; exit 1}}' > $@.tmp
	@mv $@.tmp $@

# ---------------------------------------------------------------------------- host unit tests
TEST_BUILD := build/test
TEST_SRC := $(sort $(wildcard test/test_core/*.cpp))
HOST_CXX ?= g++
HOST_FLAGS := -std=gnu++11 -g -O1 -Wall -Wextra -Werror -fsanitize=address,undefined \
              -fno-sanitize-recover=all -fno-omit-frame-pointer

$(TEST_BUILD)/vectors.inc: $(VECTORS) test/gen_vectors.py
	@mkdir -p $(dir $@)
	$(PYTHON) test/gen_vectors.py $< $@

$(TEST_BUILD)/core_tests: $(TEST_SRC) $(LIB_SRC) $(wildcard lib/rpcore/*.h test/test_core/*.h) $(TEST_BUILD)/vectors.inc Makefile
	$(HOST_CXX) $(HOST_FLAGS) $(PROJECT_FLAGS) -Ilib/rpcore -Itest/test_core -I$(TEST_BUILD) \
	  $(TEST_SRC) $(LIB_SRC) -o $@

test: $(TEST_BUILD)/core_tests
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ./$<

print-config:
	@echo "src_dir=src"
	@echo "lib_dir=lib"
	@echo "test_dir=test"
	@echo "sources=$(SRC) $(LIB_SRC)"
	@echo "test_sources=$(TEST_SRC)"
	@echo "variant=$(VARIANT)"
	@echo "project_flags=$(PROJECT_FLAGS)"
	@echo "mcu=$(MCU)"
	@echo "f_cpu=$(F_CPU)"
	@echo "board_defines=$(BOARD_DEFINES)"

clean:
	rm -rf build
