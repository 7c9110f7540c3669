#ifndef COILBOT_WIRE_STUB_H
#define COILBOT_WIRE_STUB_H
#include "Arduino.h"
#define WIRE_HAS_TIMEOUT 1
class TwoWireStub {
 public:
  void begin() {}
  void setClock(uint32_t hz) { clock_ = hz; }
  void setWireTimeout(uint32_t us, bool reset) { timeout_us_ = us; (void)reset; }
  void beginTransmission(uint8_t address);
  size_t write(const uint8_t* data, size_t len);
  uint8_t endTransmission(bool stop);
  uint32_t clock_ = 0, timeout_us_ = 0;
};
extern TwoWireStub Wire;
#endif
