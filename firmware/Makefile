# Builds the Visarm firmware for an Arduino Uno with Debian's gcc-avr, avr-libc and
# arduino-core-avr (no Arduino IDE, no network), and the simavr test harness.
#   make -C firmware            -> target/firmware/visarm.elf, visarm.hex (and the flash/RAM use)
#   make -C firmware harness    -> target/firmware/visarm-harness
# `./dev firmware` runs both.

ARDUINO ?= /usr/share/arduino/hardware/arduino/avr
OUT ?= ../target/firmware
MCU = atmega328p
F_CPU = 16000000L

CORE = $(ARDUINO)/cores/arduino
VARIANT = $(ARDUINO)/variants/standard
WIRE = $(ARDUINO)/libraries/Wire/src

CC = avr-gcc
CXX = avr-g++
COMMON = -mmcu=$(MCU) -DF_CPU=$(F_CPU) -DARDUINO=10807 -DARDUINO_AVR_UNO -DARDUINO_ARCH_AVR \
	-Os -g -Wall -ffunction-sections -fdata-sections -flto \
	-I$(CORE) -I$(VARIANT) -I$(WIRE) -I$(WIRE)/utility -MMD -MP
CFLAGS = $(COMMON) -std=gnu11 -fno-fat-lto-objects
CXXFLAGS = $(COMMON) -std=gnu++11 -fpermissive -fno-exceptions -fno-threadsafe-statics \
	-Wno-error=narrowing -fno-fat-lto-objects -DDECIMAL_DIG=17
LDFLAGS = -mmcu=$(MCU) -Os -flto -fuse-linker-plugin -Wl,--gc-sections

# The Arduino core and Wire are Debian's (arduino-core-avr), built with their warnings off (-w).
SKETCH = visarm/visarm.ino visarm/motion.cpp visarm/pca9685.cpp
CORE_C = $(wildcard $(CORE)/*.c)
CORE_CXX = $(wildcard $(CORE)/*.cpp)
CORE_S = $(wildcard $(CORE)/*.S)
LIB = $(WIRE)/Wire.cpp $(WIRE)/utility/twi.c

OBJ = $(OUT)/obj
SKETCH_O = $(OBJ)/sketch/visarm.o $(OBJ)/sketch/motion.o $(OBJ)/sketch/pca9685.o
CORE_O = $(patsubst $(CORE)/%,$(OBJ)/core/%.o,$(CORE_C) $(CORE_CXX) $(CORE_S))
LIB_O = $(OBJ)/lib/Wire.o $(OBJ)/lib/twi.o

all: $(OUT)/visarm.hex size

$(OBJ)/sketch/visarm.o: visarm/visarm.ino visarm/*.h
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS) -x c++ -c $< -o $@
$(OBJ)/sketch/%.o: visarm/%.cpp visarm/*.h
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS) -c $< -o $@
$(OBJ)/core/%.c.o: $(CORE)/%.c
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -w -c $< -o $@
$(OBJ)/core/%.cpp.o: $(CORE)/%.cpp
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS) -w -c $< -o $@
$(OBJ)/core/%.S.o: $(CORE)/%.S
	@mkdir -p $(@D)
	$(CC) $(COMMON) -x assembler-with-cpp -c $< -o $@
$(OBJ)/lib/Wire.o: $(WIRE)/Wire.cpp
	@mkdir -p $(@D)
	$(CXX) $(CXXFLAGS) -w -c $< -o $@
$(OBJ)/lib/twi.o: $(WIRE)/utility/twi.c
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -w -c $< -o $@

$(OUT)/core.a: $(CORE_O)
	rm -f $@
	avr-gcc-ar rcs $@ $^

$(OUT)/visarm.elf: $(SKETCH_O) $(LIB_O) $(OUT)/core.a
	$(CC) $(LDFLAGS) -o $@ $(SKETCH_O) $(LIB_O) $(OUT)/core.a -lm

$(OUT)/visarm.hex: $(OUT)/visarm.elf
	avr-objcopy -O ihex -R .eeprom $< $@

# Flash and RAM use against the Uno's 32256 bytes for sketches (32 KB less the bootloader)
# and 2048 bytes of RAM.
size: $(OUT)/visarm.elf
	@avr-size -C --mcu=$(MCU) $<

# (-DDECIMAL_DIG: the core's WString.cpp needs it and gcc-avr 5 defines it for C only.)

# The simavr harness (host C): the UART on a pseudo-terminal, a PCA9685 on the TWI bus.
HARNESS_CFLAGS = -O2 -g -Wall -Wextra $(shell pkg-config --cflags simavr 2>/dev/null || echo -I/usr/include/simavr)
$(OUT)/visarm-harness: harness/harness.c
	@mkdir -p $(@D)
	cc $(HARNESS_CFLAGS) -o $@ $< -lsimavr -lpthread

harness: $(OUT)/visarm-harness

.PHONY: all size harness
-include $(SKETCH_O:.o=.d) $(CORE_O:.o=.d) $(LIB_O:.o=.d)
