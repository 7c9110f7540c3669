// Minimal Arduino API stubs so firmware/coilbot/coilbot.ino compiles (and runs) on the host.
// Only what the sketch uses; behaviour recorded for firmware/host/test_sketch.cpp.
#ifndef COILBOT_ARDUINO_STUB_H
#define COILBOT_ARDUINO_STUB_H
#include <stddef.h>
#include <stdint.h>

extern uint8_t MCUSR;
unsigned long millis();

class HardwareSerialStub {
 public:
  void begin(unsigned long baud) { baud_ = baud; }
  int available();
  int read();
  size_t write(const uint8_t* data, size_t len);
  unsigned long baud_ = 0;
};
extern HardwareSerialStub Serial;
#endif
