# coilbot firmware: host tests (g++) and the ATmega328P build (avr-gcc), no Arduino IDE.
#
#   make -C firmware test            host unit tests + fuzz of the portable core, the sketch on stubs
#   make -C firmware avr             build/coilbot.elf and .hex for the Arduino Uno
#   make -C firmware simavr-test     run the AVR build under simavr, talk to it over the UART
#   make -C firmware BUILD=/tmp/x    put every output under /tmp/x
#   make -C firmware host HOST_DEFS=-DCOILBOT_CEILING_TOTAL_DUTY=5000   host build with other current ceilings
#
# Tools (Debian/Ubuntu): apt-get install -y g++ make gcc-avr avr-libc simavr libsimavr-dev libelf-dev pkg-config

BUILD ?= build
CXX ?= g++
CORE := coilbot/src/core
CORE_SRC := $(CORE)/coilbot_core.cpp
CORE_HDR := $(CORE)/coilbot_core.h
HOST_DEFS ?=
HOST_FLAGS := -std=c++17 -O1 -g -Wall -Wextra -Werror -fsanitize=address,undefined -fno-sanitize-recover=all $(HOST_DEFS)
FUZZ_FRAMES ?= 20000

AVR_CXX ?= avr-g++
AVR_OBJCOPY ?= avr-objcopy
AVR_SIZE ?= avr-size
MCU := atmega328p
F_CPU := 16000000UL
AVR_FLAGS := -mmcu=$(MCU) -DF_CPU=$(F_CPU) -Os -std=gnu++17 -Wall -Wextra -Werror \
             -fno-exceptions -fno-rtti -fno-threadsafe-statics -ffunction-sections -fdata-sections -Wl,--gc-sections

.PHONY: test host avr simavr-test clean

test: $(BUILD)/test_core $(BUILD)/hostsim $(BUILD)/test_sketch
	$(BUILD)/test_core $(FUZZ_FRAMES)
	$(BUILD)/test_sketch

# The Arduino sketch itself, against host stubs of Serial/Wire/millis/wdt.
$(BUILD)/test_sketch: host/test_sketch.cpp coilbot/coilbot.ino $(wildcard host/arduino_stubs/*.h host/arduino_stubs/avr/*.h) $(CORE_SRC) $(CORE_HDR)
	@mkdir -p $(BUILD)
	$(CXX) $(HOST_FLAGS) -Ihost/arduino_stubs -x c++ -o $@ host/test_sketch.cpp $(CORE_SRC)

host: $(BUILD)/test_core $(BUILD)/hostsim

$(BUILD)/test_core: host/test_core.cpp host/fake_bus.h $(CORE_SRC) $(CORE_HDR)
	@mkdir -p $(BUILD)
	$(CXX) $(HOST_FLAGS) -o $@ host/test_core.cpp $(CORE_SRC)

$(BUILD)/hostsim: host/hostsim.cpp host/fake_bus.h $(CORE_SRC) $(CORE_HDR)
	@mkdir -p $(BUILD)
	$(CXX) $(HOST_FLAGS) -o $@ host/hostsim.cpp $(CORE_SRC)

avr: $(BUILD)/coilbot.hex

$(BUILD)/coilbot.elf: avr/main.cpp $(CORE_SRC) $(CORE_HDR)
	@mkdir -p $(BUILD)
	$(AVR_CXX) $(AVR_FLAGS) -o $@ avr/main.cpp $(CORE_SRC)
	$(AVR_SIZE) $@

$(BUILD)/coilbot.hex: $(BUILD)/coilbot.elf
	$(AVR_OBJCOPY) -O ihex -R .eeprom $< $@

$(BUILD)/simavr_harness: sim/simavr_harness.cpp $(CORE_SRC) $(CORE_HDR)
	@mkdir -p $(BUILD)
	$(CXX) -std=c++17 -O1 -g -Wall -o $@ sim/simavr_harness.cpp $(CORE_SRC) $$(pkg-config --cflags --libs simavr) -lelf

simavr-test: $(BUILD)/coilbot.elf $(BUILD)/simavr_harness
	$(BUILD)/simavr_harness $(BUILD)/coilbot.elf

clean:
	rm -rf $(BUILD)
