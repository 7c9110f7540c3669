// coilbot coil controller for the Arduino Uno (Arduino IDE / arduino-cli build).
//
// All protocol, watchdog and chip logic is the portable core in src/core
// (host-tested with g++, see firmware/Makefile); this sketch only binds it to
// Wire (I2C) and Serial.  firmware/avr/main.cpp is the same firmware without
// the Arduino core, built with plain avr-gcc and run under simavr in CI.
#include <Wire.h>
#include <avr/wdt.h>

#include "src/core/coilbot_core.h"

class WireBus : public coilbot::I2CBus {
 public:
  bool write(uint8_t address, const uint8_t* data, uint8_t len) override {
    Wire.beginTransmission(address);
    Wire.write(data, len);  // at most 5 bytes: well inside Wire's 32-byte buffer
    return Wire.endTransmission(true) == 0;
  }
};

class SerialOut : public coilbot::Output {
 public:
  void write(const uint8_t* data, uint16_t len) override { Serial.write(data, len); }
};

static WireBus bus;
static SerialOut out;
static coilbot::Core core(bus, out);

void setup() {
  MCUSR = 0;
  wdt_disable();
  Serial.begin(115200);
  Wire.begin();
  Wire.setClock(100000);
#if defined(WIRE_HAS_TIMEOUT)
  Wire.setWireTimeout(3000, true);  // a stuck bus must not stall the watchdog logic
#endif
  core.boot();
  wdt_enable(WDTO_1S);
}

void loop() {
  wdt_reset();
  while (Serial.available() > 0) core.receive((uint8_t)Serial.read(), millis());
  core.tick(millis());
}
