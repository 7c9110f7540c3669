// Host-side stand-ins for the I2C bus and the serial port, for tests.
//
// FakeBus models what decides an acknowledge on the real bus: which devices
// are wired to the root bus or behind which TCA9548A channel, the mux's
// control register, and the PCA9685 All-Call address (answered until MODE1
// bit 0 is cleared).  It also keeps register images of the PCA9685 LED
// registers and SX1509 data/direction registers, enough to check outputs.
#ifndef COILBOT_FAKE_BUS_H
#define COILBOT_FAKE_BUS_H

#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "../coilbot/src/core/coilbot_core.h"

struct FakeDevice {
  char kind;        // 'p' PCA9685, 's' SX1509
  uint8_t address;  // 7-bit
  int channel;      // -1: root bus, else mux channel
  uint8_t regs[256];
  bool allcall;
  bool reset_armed;

  void power_on() {
    memset(regs, 0, sizeof regs);
    if (kind == 'p') {
      regs[0x00] = 0x11;
      regs[0x01] = 0x04;
      for (int c = 0; c < 16; ++c) regs[0x06 + 4 * c + 3] = 0x10;
      regs[0xFD] = 0x10;
      regs[0xFE] = 0x1E;
      allcall = true;
    } else {
      regs[0x0E] = regs[0x0F] = regs[0x10] = regs[0x11] = 0xFF;
      allcall = false;
    }
    reset_armed = false;
  }

  void write(const uint8_t* d, uint8_t n) {
    if (n == 0) return;
    uint8_t reg = d[0];
    for (uint8_t i = 1; i < n; ++i) {
      uint8_t b = d[i];
      if (kind == 'p') {
        if (reg == 0xFE && !(regs[0] & 0x10)) {
        } else {
          if (reg >= 0xFA && reg <= 0xFD)
            for (int c = 0; c < 16; ++c) regs[0x06 + 4 * c + (reg - 0xFA)] = b;
          regs[reg] = b;
          if (reg == 0x00) allcall = (b & 0x01) != 0;
        }
        if (regs[0] & 0x20) {
          reg = (uint8_t)(reg + 1);
          if (reg == 0x46) reg = 0;
        }
      } else {
        if (reg == 0x7D) {
          if (reset_armed && b == 0x34) {
            power_on();
            reg = (uint8_t)(reg + 1);
            continue;
          }
          reset_armed = (b == 0x12);
        } else if (reg < 128) {
          regs[reg] = b;
        }
        reg = (uint8_t)(reg + 1);
      }
    }
  }

  // Duty in 1/4096 units (4096 = full on), as the chip drives it.
  int duty4096(int ch) const {
    if (regs[0] & 0x10) return 0;
    const uint8_t* r = regs + 0x06 + 4 * ch;
    if (r[3] & 0x10) return 0;
    if (r[1] & 0x10) return 4096;
    int on = r[0] | ((r[1] & 0x0F) << 8), off = r[2] | ((r[3] & 0x0F) << 8);
    return ((off - on) % 4096 + 4096) % 4096;
  }

  int level(int pin) const {
    uint8_t dir = pin < 8 ? regs[0x0F] : regs[0x0E];
    uint8_t data = pin < 8 ? regs[0x11] : regs[0x10];
    uint8_t bit = (uint8_t)(1u << (pin % 8));
    if (dir & bit) return 0;
    return (data & bit) ? 1 : 0;
  }
};

class FakeBus : public coilbot::I2CBus {
 public:
  FakeDevice devices[32];
  int n_devices = 0;
  int mux_address = -1;
  uint8_t mux_control = 0;
  bool log = false;        // print every write as "I <addr> <hex>"
  int fail_address = -1;   // NACK this address (fault injection)
  long writes = 0;

  FakeDevice& add(char kind, uint8_t address, int channel) {
    FakeDevice& d = devices[n_devices++];
    d.kind = kind;
    d.address = address;
    d.channel = channel;
    d.power_on();
    return d;
  }

  FakeDevice* find(char kind, uint8_t address, int channel) {
    for (int i = 0; i < n_devices; ++i)
      if (devices[i].kind == kind && devices[i].address == address && devices[i].channel == channel) return &devices[i];
    return 0;
  }

  bool reachable(const FakeDevice& d) const {
    return d.channel < 0 || (mux_address >= 0 && (mux_control & (1u << d.channel)));
  }

  bool write(uint8_t address, const uint8_t* data, uint8_t len) override {
    ++writes;
    if (log) {
      printf("I %02x ", address);
      for (uint8_t i = 0; i < len; ++i) printf("%02x", data[i]);
      printf("\n");
    }
    if (address == fail_address) return false;
    if (address == 0x00) {
      if (len == 1 && data[0] == 0x06)
        for (int i = 0; i < n_devices; ++i)
          if (devices[i].kind == 'p' && reachable(devices[i])) devices[i].power_on();
      return true;
    }
    bool hit = false;
    if (mux_address >= 0 && address == mux_address) {
      if (len) mux_control = data[len - 1];
      hit = true;
    }
    for (int i = 0; i < n_devices; ++i) {
      FakeDevice& d = devices[i];
      if (!reachable(d)) continue;
      if (d.address == address || (d.kind == 'p' && d.allcall && address == 0x70)) {
        d.write(data, len);
        hit = true;
      }
    }
    return hit;
  }
};

class CaptureOutput : public coilbot::Output {
 public:
  uint8_t buf[1 << 16];
  uint32_t len = 0;
  void write(const uint8_t* data, uint16_t n) override {
    for (uint16_t i = 0; i < n && len < sizeof buf; ++i) buf[len++] = data[i];
  }
  void clear() { len = 0; }
};

#endif  // COILBOT_FAKE_BUS_H
