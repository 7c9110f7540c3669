// Compile the Arduino sketch against host stubs of Serial/Wire/millis and run it:
// setup(), then frames in through Serial, I2C out through Wire, replies back.
#include <stdio.h>
#include <string.h>

#include <vector>

#include "arduino_stubs/Arduino.h"
#include "arduino_stubs/Wire.h"
#include "arduino_stubs/avr/wdt.h"

uint8_t MCUSR = 0x08;
int wdt_enabled = 0, wdt_resets = 0;
static unsigned long now_ms = 0;
unsigned long millis() { return now_ms; }

static std::vector<uint8_t> rx, tx;
static size_t rx_pos = 0;
int HardwareSerialStub::available() { return (int)(rx.size() - rx_pos); }
int HardwareSerialStub::read() { return rx_pos < rx.size() ? rx[rx_pos++] : -1; }
size_t HardwareSerialStub::write(const uint8_t* d, size_t n) { tx.insert(tx.end(), d, d + n); return n; }
HardwareSerialStub Serial;

struct Tx { uint8_t addr; std::vector<uint8_t> data; };
static std::vector<Tx> i2c;
void TwoWireStub::beginTransmission(uint8_t a) { i2c.push_back({a, {}}); }
size_t TwoWireStub::write(const uint8_t* d, size_t n) { i2c.back().data.insert(i2c.back().data.end(), d, d + n); return n; }
uint8_t TwoWireStub::endTransmission(bool) { return 0; }  // every device acknowledges
TwoWireStub Wire;

#include "../coilbot/coilbot.ino"

static int failures = 0;
#define CHECK(c) do { if (!(c)) { ++failures; fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #c); } } while (0)

static void send(uint8_t seq, uint8_t cmd, const uint8_t* p, uint8_t n) {
  uint8_t raw[64], enc[80];
  raw[0] = seq; raw[1] = cmd;
  if (n) memcpy(raw + 2, p, n);
  uint16_t crc = coilbot::crc16_ccitt(raw, 2 + n);
  raw[2 + n] = (uint8_t)(crc >> 8); raw[3 + n] = (uint8_t)crc;
  uint16_t m = coilbot::cobs_encode(raw, 4 + n, enc);
  rx.insert(rx.end(), enc, enc + m);
  rx.push_back(0);
}

int main() {
  setup();
  CHECK(Serial.baud_ == 115200 && Wire.clock_ == 100000 && wdt_enabled == WDTO_1S && MCUSR == 0);
  CHECK(i2c.size() == 1 && i2c[0].addr == 0x00 && i2c[0].data == std::vector<uint8_t>{0x06});  // boot SWRST
  send(1, 0x01, 0, 0);  // HELLO
  uint8_t cfg[21] = {0, 0xFF, 0, 0x40, 0x3E};
  for (int c = 0; c < 16; ++c) cfg[5 + c] = (uint8_t)c;
  send(2, 0x02, cfg, 21);
  uint8_t set[5] = {1, 0, 3, 0xE8, 0x83};  // ch 3, dir 1, duty 1000
  send(3, 0x03, set, 5);
  send(4, 0x04, 0, 0);
  loop();
  CHECK(wdt_resets == 1);
  int frames = 0;
  for (uint8_t b : tx) frames += b == 0;
  CHECK(frames == 4);
  bool led3 = false;
  for (auto& t : i2c) led3 = led3 || (t.addr == 0x40 && t.data == std::vector<uint8_t>{0x12, 0, 0, 0xE8, 0x03});
  CHECK(led3);
  size_t before = i2c.size();
  now_ms = 499;
  loop();
  CHECK(i2c.size() == before);
  now_ms = 500;  // 500 ms without a frame: the watchdog writes ALL_LED_OFF
  loop();
  CHECK(i2c.size() > before && i2c[before].addr == 0x40 &&
        i2c[before].data == (std::vector<uint8_t>{0xFA, 0, 0, 0, 0x10}));
  printf("sketch: %zu I2C writes, %d reply frames, %d failures\n", i2c.size(), frames, failures);
  return failures ? 1 : 0;
}
