// coilbot coil-controller firmware core.  See coilbot_core.h and docs/protocol.md.
// Mirrors src/coilbot/hardware/firmware_model.py statement by statement; the
// host test compares both on the same byte streams.
#include "coilbot_core.h"

namespace coilbot {

namespace {
const uint8_t ALLCALL = 0x70;
const uint8_t FULL = 0x10;  // PCA9685 LEDn_ON_H / LEDn_OFF_H bit 4

bool is_sx_address(uint8_t a) { return a == 0x3E || a == 0x3F || a == 0x70 || a == 0x71; }

void put_le(uint8_t* out, uint32_t v, uint8_t bytes) {
  for (uint8_t i = 0; i < bytes; ++i) out[i] = (uint8_t)(v >> (8 * i));
}

uint32_t get_le(const uint8_t* in, uint8_t bytes) {
  uint32_t v = 0;
  for (uint8_t i = 0; i < bytes; ++i) v |= (uint32_t)in[i] << (8 * i);
  return v;
}
}  // namespace

uint16_t crc16_ccitt(const uint8_t* data, uint16_t len, uint16_t crc) {
  for (uint16_t i = 0; i < len; ++i) {
    crc ^= (uint16_t)data[i] << 8;
    for (uint8_t b = 0; b < 8; ++b) crc = (crc & 0x8000) ? (uint16_t)((crc << 1) ^ 0x1021) : (uint16_t)(crc << 1);
  }
  return crc;
}

uint16_t cobs_encode(const uint8_t* in, uint16_t len, uint8_t* out) {
  uint16_t code_at = 0, o = 1;
  uint8_t code = 1;
  for (uint16_t i = 0; i < len; ++i) {
    if (in[i] == 0) {
      out[code_at] = code;
      code_at = o++;
      code = 1;
    } else {
      out[o++] = in[i];
      if (++code == 0xFF) {
        out[code_at] = code;
        code_at = o++;
        code = 1;
      }
    }
  }
  out[code_at] = code;
  return o;
}

int16_t cobs_decode_inplace(uint8_t* buf, uint16_t len) {
  // Writing position never overtakes reading position, so decoding in place is safe.
  uint16_t i = 0, o = 0;
  while (i < len) {
    uint8_t code = buf[i];
    if (code == 0) return -1;
    uint16_t end = i + code;
    if (end > len) return -1;
    for (uint16_t k = i + 1; k < end; ++k) {
      if (buf[k] == 0) return -1;
      buf[o++] = buf[k];
    }
    i = end;
    if (code != 0xFF && i < len) buf[o++] = 0;
  }
  return (int16_t)o;
}

Core::Core(I2CBus& bus, Output& out) : bus_(bus), out_(out) {
  for (uint8_t u = 0; u < MAX_UNITS; ++u) {
    units_[u].configured = 0;
    for (uint8_t c = 0; c < CHANNELS; ++c) staged_[u][c] = active_[u][c] = 0;
  }
  rx_len_ = 0;
  rx_overflow_ = false;
  has_last_ = false;
  last_seq_ = 0;
  cache_len_ = 0;
  last_valid_ms_ = 0;
  now_ms_ = 0;
  flags_ = 0;
  frames_ok_ = frames_bad_ = 0;
  last_error_ = 0;
  i2c_errors_ = 0;
  max_coil_duty_ = CEILING_COIL_DUTY;
  max_total_duty_ = CEILING_TOTAL_DUTY;
}

void Core::boot() {
  const uint8_t swrst = 0x06;
  bus_.write(0x00, &swrst, 1);
}

uint8_t Core::energised_count() const {
  uint8_t n = 0;
  for (uint8_t u = 0; u < MAX_UNITS; ++u)
    for (uint8_t c = 0; c < CHANNELS; ++c)
      if (active_[u][c] & 0x0FFF) ++n;
  return n;
}

void Core::receive(uint8_t byte, uint32_t now_ms) {
  now_ms_ = now_ms;
  if (byte == 0) {
    if (rx_overflow_) {
      reject(0, 0, ERR_TOO_LONG);
    } else if (rx_len_ > 0) {
      frame(rx_len_);
    }
    rx_len_ = 0;
    rx_overflow_ = false;
  } else if (!rx_overflow_) {
    if (rx_len_ >= MAX_ENCODED) {
      rx_overflow_ = true;
      rx_len_ = 0;
    } else {
      rx_[rx_len_++] = byte;
    }
  }
}

void Core::tick(uint32_t now_ms) {
  now_ms_ = now_ms;
  if (energised_count() > 0 && (uint32_t)(now_ms_ - last_valid_ms_) >= WATCHDOG_MS) {
    all_off();
    flags_ |= STATUS_WATCHDOG_TRIPPED;
  }
}

void Core::send(uint8_t seq, uint8_t cmd, const uint8_t* payload, uint8_t len, bool cache) {
  uint8_t raw[2 + 40 + 2];
  uint8_t enc[sizeof(raw) + 2 + 1];
  raw[0] = seq;
  raw[1] = cmd;
  for (uint8_t i = 0; i < len; ++i) raw[2 + i] = payload[i];
  uint16_t crc = crc16_ccitt(raw, 2 + len);
  raw[2 + len] = (uint8_t)(crc >> 8);
  raw[3 + len] = (uint8_t)crc;
  uint16_t n = cobs_encode(raw, 4 + len, enc);
  enc[n++] = 0;
  if (cache) {
    for (uint16_t i = 0; i < n; ++i) cache_[i] = enc[i];
    cache_len_ = (uint8_t)n;
  }
  out_.write(enc, n);
}

void Core::reject(uint8_t seq, uint8_t cmd, uint8_t code) {
  ++frames_bad_;
  last_error_ = code;
  uint8_t p[2] = {cmd, code};
  send(seq, NAK, p, 2, false);
}

void Core::frame(uint16_t len) {
  int16_t n = cobs_decode_inplace(rx_, len);
  if (n < 0 || n < 4) {
    reject(0, 0, ERR_BAD_FRAME);
    return;
  }
  uint16_t body = (uint16_t)n - 2;
  uint16_t crc = (uint16_t)((rx_[body] << 8) | rx_[body + 1]);
  if (crc16_ccitt(rx_, body) != crc) {
    reject(0, 0, ERR_BAD_CRC);
    return;
  }
  uint8_t seq = rx_[0], cmd = rx_[1];
  uint8_t reply[40];
  uint8_t reply_len = 0;
  if (cmd == CMD_HELLO) {
    // Always answered, never cached, window left alone: a replayed HELLO
    // cannot re-open it for old frames.  The reply carries the next seq.
    last_valid_ms_ = now_ms_;
    uint8_t rcmd = execute(cmd, rx_ + 2, body - 2, reply, &reply_len);
    if (rcmd == NAK) last_error_ = reply[1];
    ++frames_ok_;
    send(seq, rcmd, reply, reply_len, false);
    return;
  }
  bool repeat = false;
  if (has_last_) {
    uint8_t ahead = (uint8_t)(seq - last_seq_);
    if (ahead == 0) {
      repeat = true;
    } else if (ahead > 128) {
      reject(seq, cmd, ERR_STALE_SEQ);
      return;
    }
  }
  last_valid_ms_ = now_ms_;
  if (repeat) {
    out_.write(cache_, cache_len_);
    return;
  }
  uint8_t rcmd = execute(cmd, rx_ + 2, body - 2, reply, &reply_len);
  if (rcmd == NAK) last_error_ = reply[1];
  ++frames_ok_;
  has_last_ = true;
  last_seq_ = seq;
  send(seq, rcmd, reply, reply_len, true);
}

uint8_t Core::execute(uint8_t cmd, const uint8_t* p, uint16_t len, uint8_t* reply, uint8_t* rlen) {
#define NAK_WITH(code) \
  do {                 \
    reply[0] = cmd;    \
    reply[1] = (code); \
    *rlen = 2;         \
    return NAK;        \
  } while (0)
  const uint8_t ack = (uint8_t)(cmd | REPLY_BIT);
  uint8_t err = 0;
  *rlen = 0;
  switch (cmd) {
    case CMD_HELLO: {
      if (len) NAK_WITH(ERR_BAD_LENGTH);
      flags_ = 0;
      const uint8_t r[8] = {PROTOCOL_VERSION, FW_MAJOR, FW_MINOR, FW_PATCH, MAX_UNITS,
                            (uint8_t)(WATCHDOG_MS & 0xFF), (uint8_t)(WATCHDOG_MS >> 8),
                            (uint8_t)(has_last_ ? last_seq_ + 1 : 0)};
      for (uint8_t i = 0; i < 8; ++i) reply[i] = r[i];
      *rlen = 8;
      return ack;
    }
    case CMD_HEARTBEAT:
      if (len) NAK_WITH(ERR_BAD_LENGTH);
      return ack;
    case CMD_STATUS: {
      if (len) NAK_WITH(ERR_BAD_LENGTH);
      uint8_t count = energised_count();
      reply[0] = (uint8_t)(flags_ | (count ? STATUS_ENERGISED : 0));
      reply[1] = count;
      for (uint8_t i = 0; i < 4; ++i) reply[2 + i] = (uint8_t)(now_ms_ >> (8 * i));
      reply[6] = (uint8_t)frames_ok_;
      reply[7] = (uint8_t)(frames_ok_ >> 8);
      reply[8] = (uint8_t)frames_bad_;
      reply[9] = (uint8_t)(frames_bad_ >> 8);
      reply[10] = last_error_;
      reply[11] = (uint8_t)i2c_errors_;
      reply[12] = (uint8_t)(i2c_errors_ >> 8);
      *rlen = 13;
      return ack;
    }
    case CMD_ALL_OFF:
      if (len) NAK_WITH(ERR_BAD_LENGTH);
      if (!all_off()) NAK_WITH(ERR_I2C);
      return ack;
    case CMD_APPLY:
      if (len) NAK_WITH(ERR_BAD_LENGTH);
      if (!staged_within_limits()) {
        // Refused before any register is touched; the pattern is dropped, the coils keep theirs.
        for (uint8_t u = 0; u < MAX_UNITS; ++u)
          for (uint8_t c = 0; c < CHANNELS; ++c) staged_[u][c] = active_[u][c];
        NAK_WITH(ERR_OVER_LIMIT);
      }
      if (!apply()) {
        all_off();
        NAK_WITH(ERR_I2C);
      }
      return ack;
    case CMD_SET_COILS:
      err = set_coils(p, len);
      break;
    case CMD_READ_UNIT: {
      if (len != 1) NAK_WITH(ERR_BAD_LENGTH);
      if (p[0] >= MAX_UNITS) NAK_WITH(ERR_BAD_ARG);
      if (!units_[p[0]].configured) NAK_WITH(ERR_NOT_CONFIGURED);
      for (uint8_t c = 0; c < CHANNELS; ++c) {
        reply[2 * c] = (uint8_t)active_[p[0]][c];
        reply[2 * c + 1] = (uint8_t)(active_[p[0]][c] >> 8);
      }
      *rlen = 2 * CHANNELS;
      return ack;
    }
    case CMD_CONFIG_UNIT:
      err = config_unit(p, len);
      break;
    case CMD_LIMITS:
      err = limits(p, len, reply, rlen);
      break;
    default:
      err = ERR_UNKNOWN_CMD;
  }
  if (err) NAK_WITH(err);
  return ack;
#undef NAK_WITH
}

uint8_t Core::set_coils(const uint8_t* p, uint16_t len) {
  if (len == 0 || len != 1u + 4u * p[0]) return ERR_BAD_LENGTH;
  // Validate every entry before staging any: a rejected frame changes nothing.
  for (uint8_t k = 0; k < p[0]; ++k) {
    const uint8_t* e = p + 1 + 4 * k;
    uint16_t value = (uint16_t)(e[2] | (e[3] << 8));
    if (e[0] >= MAX_UNITS || e[1] >= CHANNELS || (value & 0x7000)) return ERR_BAD_ARG;
    if (!units_[e[0]].configured) return ERR_NOT_CONFIGURED;
    if ((value & 0x0FFF) > max_coil_duty_) return ERR_OVER_LIMIT;
  }
  for (uint8_t k = 0; k < p[0]; ++k) {
    const uint8_t* e = p + 1 + 4 * k;
    staged_[e[0]][e[1]] = (uint16_t)(e[2] | (e[3] << 8));
  }
  return 0;
}

uint8_t Core::config_unit(const uint8_t* p, uint16_t len) {
  if (len != 5u + CHANNELS) return ERR_BAD_LENGTH;
  uint8_t unit = p[0], mux = p[1], mux_ch = p[2], pca = p[3], sx = p[4];
  bool ok = unit < MAX_UNITS && pca >= 0x40 && pca <= 0x7F && pca != ALLCALL && is_sx_address(sx) &&
            ((mux == NO_MUX && mux_ch == 0) || (mux >= 0x71 && mux <= 0x77 && mux_ch < 8));
  uint16_t seen = 0;
  for (uint8_t c = 0; c < CHANNELS && ok; ++c) {
    if (p[5 + c] >= CHANNELS || (seen & (1u << p[5 + c]))) ok = false;
    else seen |= (uint16_t)(1u << p[5 + c]);
  }
  if (!ok) return ERR_BAD_ARG;
  if (units_[unit].configured) unit_off(unit);
  units_[unit].configured = 0;
  for (uint8_t c = 0; c < CHANNELS; ++c) staged_[unit][c] = active_[unit][c] = 0;
  UnitConfig cfg;
  cfg.configured = 1;
  cfg.mux_address = mux;
  cfg.mux_channel = mux_ch;
  cfg.pca = pca;
  cfg.sx = sx;
  for (uint8_t c = 0; c < CHANNELS; ++c) cfg.pins[c] = p[5 + c];
  if (!init_unit(cfg)) return ERR_I2C;
  units_[unit] = cfg;
  return 0;
}

uint8_t Core::limits(const uint8_t* p, uint16_t len, uint8_t* reply, uint8_t* rlen) {
  if (len != 0 && len != 6) return ERR_BAD_LENGTH;
  if (len == 6) {
    uint16_t coil = (uint16_t)get_le(p, 2);
    uint32_t total = get_le(p + 2, 4);
    if (coil > CEILING_COIL_DUTY || total > CEILING_TOTAL_DUTY) return ERR_BAD_ARG;
    max_coil_duty_ = coil;
    max_total_duty_ = total;
    // What is on the coils was checked against the old limits: switch it off.
    if (!all_off()) return ERR_I2C;
  }
  put_le(reply, max_coil_duty_, 2);
  put_le(reply + 2, max_total_duty_, 4);
  put_le(reply + 6, CEILING_COIL_DUTY, 2);
  put_le(reply + 8, CEILING_TOTAL_DUTY, 4);
  *rlen = 12;
  return 0;
}

bool Core::write(uint8_t address, const uint8_t* data, uint8_t len) {
  if (bus_.write(address, data, len)) return true;
  ++i2c_errors_;
  flags_ |= STATUS_I2C_FAULT;
  return false;
}

bool Core::select(const UnitConfig& cfg) {
  if (cfg.mux_address == NO_MUX) return true;
  uint8_t mask = (uint8_t)(1u << cfg.mux_channel);
  return write(cfg.mux_address, &mask, 1);
}

bool Core::init_unit(const UnitConfig& cfg) {
  if (!select(cfg)) return false;
  // PCA9685s still at power-on answer the All-Call address 0x70, which an
  // SX1509 may own: switch All-Call off on this segment first (may be NACKed).
  const uint8_t allcall_off[2] = {0x00, 0x10};
  bus_.write(ALLCALL, allcall_off, 2);
  const uint8_t mode1_sleep[2] = {0x00, 0x10}, prescale[2] = {0xFE, 0x03}, mode1_wake[2] = {0x00, 0x20},
                mode2[2] = {0x01, 0x04}, all_off_regs[5] = {0xFA, 0, 0, 0, FULL}, key1[2] = {0x7D, 0x12},
                key2[2] = {0x7D, 0x34}, data_low[3] = {0x10, 0, 0}, dir_out[3] = {0x0E, 0, 0};
  return write(cfg.pca, mode1_sleep, 2) && write(cfg.pca, prescale, 2) && write(cfg.pca, mode1_wake, 2) &&
         write(cfg.pca, mode2, 2) && write(cfg.pca, all_off_regs, 5) && write(cfg.sx, key1, 2) &&
         write(cfg.sx, key2, 2) && write(cfg.sx, data_low, 3) && write(cfg.sx, dir_out, 3);
}

bool Core::unit_off(uint8_t u) {
  for (uint8_t c = 0; c < CHANNELS; ++c) staged_[u][c] = active_[u][c] = 0;
  const UnitConfig& cfg = units_[u];
  if (!cfg.configured) return true;
  if (!select(cfg)) return false;
  const uint8_t all_off_regs[5] = {0xFA, 0, 0, 0, FULL}, data_low[3] = {0x10, 0, 0};
  bool ok = write(cfg.pca, all_off_regs, 5);
  bool ok2 = write(cfg.sx, data_low, 3);
  return ok2 && ok;
}

bool Core::all_off() {
  bool ok = true;
  for (uint8_t u = 0; u < MAX_UNITS; ++u) ok = unit_off(u) && ok;
  return ok;
}

bool Core::write_channel(uint8_t pca, uint8_t ch, uint16_t duty) {
  uint8_t d[5] = {(uint8_t)(0x06 + 4 * ch), 0, 0, 0, 0};
  if (duty == 0) {
    d[4] = FULL;
  } else if (duty >= MAX_DUTY) {
    d[2] = FULL;
  } else {
    d[3] = (uint8_t)duty;
    d[4] = (uint8_t)(duty >> 8);
  }
  return write(pca, d, 5);
}

bool Core::staged_within_limits() const {
  uint32_t total = 0;
  for (uint8_t u = 0; u < MAX_UNITS; ++u)
    for (uint8_t c = 0; c < CHANNELS; ++c) {
      uint16_t duty = staged_[u][c] & 0x0FFF;
      if (duty > max_coil_duty_) return false;
      total += duty;
    }
  return total <= max_total_duty_;
}

bool Core::apply() {
  for (uint8_t u = 0; u < MAX_UNITS; ++u) {
    const UnitConfig& cfg = units_[u];
    if (!cfg.configured) continue;
    bool same = true;
    for (uint8_t c = 0; c < CHANNELS; ++c)
      if (staged_[u][c] != active_[u][c]) same = false;
    if (same) continue;
    if (!select(cfg)) return false;
    uint16_t flipped = 0, zeroed = 0;
    for (uint8_t c = 0; c < CHANNELS; ++c) {
      if ((staged_[u][c] ^ active_[u][c]) & DIRECTION_BIT) {
        flipped |= (uint16_t)(1u << c);
        if (active_[u][c] & 0x0FFF) zeroed |= (uint16_t)(1u << c);
      }
    }
    // Never reverse a driven coil: zero it, switch PHASE, then set the duty.
    for (uint8_t c = 0; c < CHANNELS; ++c)
      if ((zeroed >> c) & 1)
        if (!write_channel(cfg.pca, c, 0)) return false;
    if (flipped) {
      uint8_t data_a = 0, data_b = 0;
      for (uint8_t c = 0; c < CHANNELS; ++c) {
        if (staged_[u][c] & DIRECTION_BIT) {
          uint8_t pin = cfg.pins[c];
          if (pin < 8) data_a |= (uint8_t)(1u << pin);
          else data_b |= (uint8_t)(1u << (pin - 8));
        }
      }
      const uint8_t d[3] = {0x10, data_b, data_a};
      if (!write(cfg.sx, d, 3)) return false;
    }
    for (uint8_t c = 0; c < CHANNELS; ++c) {
      uint16_t nd = staged_[u][c] & 0x0FFF, od = active_[u][c] & 0x0FFF;
      if (nd != od || (((zeroed >> c) & 1) && nd))
        if (!write_channel(cfg.pca, c, nd)) return false;
    }
    for (uint8_t c = 0; c < CHANNELS; ++c) active_[u][c] = staged_[u][c];
  }
  return true;
}

}  // namespace coilbot
