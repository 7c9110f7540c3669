// coilbot coil-controller firmware core: protocol, watchdog, PCA9685/SX1509 logic.
//
// Portable C++ (no heap, no STL, no exceptions): the same file builds for
// the ATmega328P (Arduino sketch or bare avr-gcc) and for the host, where
// firmware/host/test_core.cpp unit-tests it.  The Python twin is
// src/coilbot/hardware/firmware_model.py; docs/protocol.md is normative.
#ifndef COILBOT_CORE_H
#define COILBOT_CORE_H

#include <stdint.h>

namespace coilbot {

const uint8_t PROTOCOL_VERSION = 1;
const uint8_t FW_MAJOR = 1, FW_MINOR = 1, FW_PATCH = 0;
const uint16_t MAX_PAYLOAD = 250;
const uint16_t MAX_FRAME = MAX_PAYLOAD + 4;
const uint16_t MAX_ENCODED = MAX_FRAME + MAX_FRAME / 254 + 1;
const uint8_t MAX_UNITS = 8;
const uint8_t CHANNELS = 16;
const uint16_t MAX_DUTY = 4095;
const uint32_t WATCHDOG_MS = 500;
const uint8_t NO_MUX = 0xFF;
const uint8_t NAK = 0xFF;
const uint8_t REPLY_BIT = 0x80;
const uint16_t DIRECTION_BIT = 0x8000;

// Current limits, in PWM duty counts: per coil, and summed over every coil.
// The compile-time ceilings are the shipped hardware's ratings at its full
// scale (duty 4095 = 1 A): the DRV8838's 1 A per coil and the 60 A supply
// (paper, section II.B), so 60 * 4095 counts in total.  LIMITS lowers the
// limits at run time (the host sends its board map's), never above these;
// other hardware rebuilds with -DCOILBOT_CEILING_COIL_DUTY=... and
// -DCOILBOT_CEILING_TOTAL_DUTY=....
#ifndef COILBOT_CEILING_COIL_DUTY
#define COILBOT_CEILING_COIL_DUTY 4095
#endif
#ifndef COILBOT_CEILING_TOTAL_DUTY
#define COILBOT_CEILING_TOTAL_DUTY 245700UL
#endif
const uint16_t CEILING_COIL_DUTY = COILBOT_CEILING_COIL_DUTY;
const uint32_t CEILING_TOTAL_DUTY = COILBOT_CEILING_TOTAL_DUTY;
static_assert(COILBOT_CEILING_COIL_DUTY <= 4095, "a coil cannot exceed full duty");
static_assert(COILBOT_CEILING_TOTAL_DUTY <= 4095UL * CHANNELS * MAX_UNITS, "the total ceiling exceeds every coil at full duty");

enum Cmd : uint8_t {
  CMD_HELLO = 0x01,
  CMD_CONFIG_UNIT = 0x02,
  CMD_SET_COILS = 0x03,
  CMD_APPLY = 0x04,
  CMD_ALL_OFF = 0x05,
  CMD_HEARTBEAT = 0x06,
  CMD_STATUS = 0x07,
  CMD_READ_UNIT = 0x08,
  CMD_LIMITS = 0x09,
};

enum Err : uint8_t {
  ERR_BAD_FRAME = 0x01,
  ERR_BAD_CRC = 0x02,
  ERR_UNKNOWN_CMD = 0x03,
  ERR_BAD_LENGTH = 0x04,
  ERR_BAD_ARG = 0x05,
  ERR_NOT_CONFIGURED = 0x06,
  ERR_STALE_SEQ = 0x07,
  ERR_I2C = 0x08,
  ERR_TOO_LONG = 0x09,
  ERR_OVER_LIMIT = 0x0A,
};

const uint8_t STATUS_ENERGISED = 0x01;
const uint8_t STATUS_WATCHDOG_TRIPPED = 0x02;
const uint8_t STATUS_I2C_FAULT = 0x04;

// An I2C master: one write transaction (START, address+W, data, STOP).
// Returns true when every byte was acknowledged.
class I2CBus {
 public:
  virtual bool write(uint8_t address, const uint8_t* data, uint8_t len) = 0;
};

// The serial link back to the host.
class Output {
 public:
  virtual void write(const uint8_t* data, uint16_t len) = 0;
};

uint16_t crc16_ccitt(const uint8_t* data, uint16_t len, uint16_t crc = 0xFFFF);
// COBS-encode len bytes into out (capacity >= len + len/254 + 1); returns the encoded length.
uint16_t cobs_encode(const uint8_t* in, uint16_t len, uint8_t* out);
// Decode in place; returns the decoded length or -1 when malformed.
int16_t cobs_decode_inplace(uint8_t* buf, uint16_t len);

struct UnitConfig {
  uint8_t configured;
  uint8_t mux_address;
  uint8_t mux_channel;
  uint8_t pca;
  uint8_t sx;
  uint8_t pins[CHANNELS];
};

class Core {
 public:
  Core(I2CBus& bus, Output& out);
  // Reset every PCA9685 on the root bus (general call SWRST): outputs off after an MCU reset.
  void boot();
  // One received byte at time now_ms (milliseconds, wrapping).
  void receive(uint8_t byte, uint32_t now_ms);
  // Watchdog: no valid frame for WATCHDOG_MS while energised -> every coil off.
  void tick(uint32_t now_ms);

  // Introspection (tests, diagnostics).
  uint16_t active(uint8_t unit, uint8_t ch) const { return active_[unit][ch]; }
  uint16_t staged(uint8_t unit, uint8_t ch) const { return staged_[unit][ch]; }
  bool configured(uint8_t unit) const { return units_[unit].configured != 0; }
  uint8_t energised_count() const;
  uint8_t flags() const { return flags_; }
  uint16_t frames_ok() const { return frames_ok_; }
  uint16_t frames_bad() const { return frames_bad_; }
  uint16_t i2c_errors() const { return i2c_errors_; }
  uint16_t max_coil_duty() const { return max_coil_duty_; }
  uint32_t max_total_duty() const { return max_total_duty_; }

 private:
  void frame(uint16_t len);
  void reject(uint8_t seq, uint8_t cmd, uint8_t code);
  void send(uint8_t seq, uint8_t cmd, const uint8_t* payload, uint8_t len, bool cache);
  // Executes a command; fills reply payload, returns the reply command code.
  uint8_t execute(uint8_t cmd, const uint8_t* payload, uint16_t len, uint8_t* reply, uint8_t* reply_len);
  // The longer commands; each returns 0 or the NAK error code.
  uint8_t set_coils(const uint8_t* payload, uint16_t len);
  uint8_t config_unit(const uint8_t* payload, uint16_t len);
  uint8_t limits(const uint8_t* payload, uint16_t len, uint8_t* reply, uint8_t* reply_len);
  bool write(uint8_t address, const uint8_t* data, uint8_t len);
  bool select(const UnitConfig& cfg);
  bool init_unit(const UnitConfig& cfg);
  bool unit_off(uint8_t unit);
  bool all_off();
  bool apply();
  bool staged_within_limits() const;
  bool write_channel(uint8_t pca, uint8_t ch, uint16_t duty);

  I2CBus& bus_;
  Output& out_;
  UnitConfig units_[MAX_UNITS];
  uint16_t staged_[MAX_UNITS][CHANNELS];
  uint16_t active_[MAX_UNITS][CHANNELS];
  uint8_t rx_[MAX_ENCODED];
  uint16_t rx_len_;
  bool rx_overflow_;
  bool has_last_;
  uint8_t last_seq_;
  uint8_t cache_[48];
  uint8_t cache_len_;
  uint32_t last_valid_ms_;
  uint32_t now_ms_;
  uint8_t flags_;
  uint16_t frames_ok_;
  uint16_t frames_bad_;
  uint8_t last_error_;
  uint16_t i2c_errors_;
  uint16_t max_coil_duty_;
  uint32_t max_total_duty_;
};

}  // namespace coilbot

#endif  // COILBOT_CORE_H
