// Host unit tests of the firmware core (g++, no framework: CHECK counts failures).
//   make -C firmware test
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../coilbot/src/core/coilbot_core.h"
#include "fake_bus.h"

using namespace coilbot;

static int failures = 0, checks = 0;
#define CHECK(cond)                                                   \
  do {                                                                \
    ++checks;                                                         \
    if (!(cond)) {                                                    \
      ++failures;                                                     \
      fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
    }                                                                 \
  } while (0)

// ---- host-side frame helpers -------------------------------------------------

struct Bytes {
  uint8_t b[600];
  uint16_t n = 0;
};

static Bytes make_frame(uint8_t seq, uint8_t cmd, const uint8_t* payload, uint16_t len) {
  uint8_t raw[300];
  raw[0] = seq;
  raw[1] = cmd;
  if (len) memcpy(raw + 2, payload, len);
  uint16_t crc = crc16_ccitt(raw, 2 + len);
  raw[2 + len] = (uint8_t)(crc >> 8);
  raw[3 + len] = (uint8_t)crc;
  Bytes out;
  out.n = cobs_encode(raw, 4 + len, out.b);
  out.b[out.n++] = 0;
  return out;
}

struct Reply {
  bool ok = false;
  uint8_t seq = 0, cmd = 0;
  uint8_t payload[64];
  uint16_t len = 0;
};

static Reply parse_reply(const uint8_t* data, uint32_t n) {
  Reply r;
  if (n < 2 || data[n - 1] != 0) return r;
  uint8_t buf[128];
  memcpy(buf, data, n - 1);
  int16_t m = cobs_decode_inplace(buf, n - 1);
  if (m < 4) return r;
  uint16_t crc = (uint16_t)((buf[m - 2] << 8) | buf[m - 1]);
  if (crc16_ccitt(buf, m - 2) != crc) return r;
  r.ok = true;
  r.seq = buf[0];
  r.cmd = buf[1];
  r.len = m - 4;
  memcpy(r.payload, buf + 2, r.len);
  return r;
}

struct Rig {
  FakeBus bus;
  CaptureOutput out;
  Core core;
  uint8_t seq = 0;
  uint32_t now = 1000;

  Rig() : core(bus, out) {
    bus.mux_address = 0x74;
    const uint8_t sx[4] = {0x3E, 0x3F, 0x70, 0x71};
    for (int u = 0; u < 8; ++u) {
      bus.add('p', (uint8_t)(0x40 + u % 4), u / 4);
      bus.add('s', sx[u % 4], u / 4);
    }
    core.boot();
  }

  Reply send_raw(const Bytes& f) {
    out.clear();
    for (uint16_t i = 0; i < f.n; ++i) core.receive(f.b[i], now);
    return parse_reply(out.buf, out.len);
  }

  Reply cmd(uint8_t c, const uint8_t* p = 0, uint16_t len = 0) { return send_raw(make_frame(++seq, c, p, len)); }

  Reply config(uint8_t unit) {
    const uint8_t sx[4] = {0x3E, 0x3F, 0x70, 0x71};
    uint8_t p[21] = {unit, 0x74, (uint8_t)(unit / 4), (uint8_t)(0x40 + unit % 4), sx[unit % 4]};
    for (int c = 0; c < 16; ++c) p[5 + c] = (uint8_t)c;
    return cmd(CMD_CONFIG_UNIT, p, 21);
  }

  Reply set(uint8_t unit, uint8_t ch, int dir, uint16_t duty) {
    uint16_t v = (uint16_t)((dir ? 0x8000 : 0) | duty);
    uint8_t p[5] = {1, unit, ch, (uint8_t)v, (uint8_t)(v >> 8)};
    return cmd(CMD_SET_COILS, p, 5);
  }

  FakeDevice& pca(int unit) { return *bus.find('p', (uint8_t)(0x40 + unit % 4), unit / 4); }
  FakeDevice& sxd(int unit) {
    const uint8_t sx[4] = {0x3E, 0x3F, 0x70, 0x71};
    return *bus.find('s', sx[unit % 4], unit / 4);
  }
};

// ---- tests -----------------------------------------------------------------------

static void test_crc_and_cobs() {
  CHECK(crc16_ccitt((const uint8_t*)"123456789", 9) == 0x29B1);  // CRC-16/CCITT-FALSE check value
  uint8_t out[400];
  CHECK(cobs_encode(0, 0, out) == 1 && out[0] == 1);
  const uint8_t z[1] = {0};
  CHECK(cobs_encode(z, 1, out) == 2 && out[0] == 1 && out[1] == 1);
  const uint8_t v[4] = {0x11, 0x22, 0x00, 0x33};
  CHECK(cobs_encode(v, 4, out) == 5);
  const uint8_t want[5] = {0x03, 0x11, 0x22, 0x02, 0x33};
  CHECK(memcmp(out, want, 5) == 0);
  uint8_t big[254];
  for (int i = 0; i < 254; ++i) big[i] = (uint8_t)(i + 1);
  uint16_t n = cobs_encode(big, 254, out);
  CHECK(n == 256 && out[0] == 0xFF && out[255] == 0x01);
  CHECK(cobs_decode_inplace(out, n) == 254 && memcmp(out, big, 254) == 0);
  uint8_t bad[3] = {0x05, 0x11, 0x22};  // block runs past the end
  CHECK(cobs_decode_inplace(bad, 3) == -1);
  // round trip of pseudo-random data with zeros
  uint32_t x = 12345;
  for (int t = 0; t < 200; ++t) {
    uint8_t data[300], enc[310];
    int len = t % 300;
    for (int i = 0; i < len; ++i) {
      x ^= x << 13; x ^= x >> 17; x ^= x << 5;
      data[i] = (x % 5 == 0) ? 0 : (uint8_t)x;
    }
    uint16_t m = cobs_encode(data, (uint16_t)len, enc);
    bool nozero = true;
    for (int i = 0; i < m; ++i) nozero = nozero && enc[i] != 0;
    CHECK(nozero);
    CHECK(cobs_decode_inplace(enc, m) == len && memcmp(enc, data, len) == 0);
  }
}

static void test_hello_and_status() {
  Rig r;
  Reply h = r.cmd(CMD_HELLO);
  CHECK(h.ok && h.cmd == (CMD_HELLO | 0x80) && h.seq == 1 && h.len == 8 && h.payload[7] == 0);
  CHECK(h.payload[0] == 1 && h.payload[4] == 8 && (h.payload[5] | h.payload[6] << 8) == 500);
  Reply s = r.cmd(CMD_STATUS);
  CHECK(s.ok && s.len == 13 && s.payload[0] == 0 && s.payload[1] == 0);
  uint32_t up = s.payload[2] | s.payload[3] << 8 | s.payload[4] << 16 | (uint32_t)s.payload[5] << 24;
  CHECK(up == 1000);
  CHECK((s.payload[6] | s.payload[7] << 8) == 1);  // frames_ok counts HELLO; STATUS counted after reply
  Reply bad = r.cmd(CMD_HELLO, (const uint8_t*)"x", 1);
  CHECK(bad.ok && bad.cmd == NAK && bad.payload[0] == CMD_HELLO && bad.payload[1] == ERR_BAD_LENGTH);
  Reply unk = r.cmd(0x42);
  CHECK(unk.ok && unk.cmd == NAK && unk.payload[1] == ERR_UNKNOWN_CMD);
}

static void test_set_apply_registers() {
  Rig r;
  r.cmd(CMD_HELLO);
  for (uint8_t u = 0; u < 8; ++u) CHECK(r.config(u).cmd == (CMD_CONFIG_UNIT | 0x80));
  CHECK(r.pca(5).regs[0] == 0x20 && r.pca(5).regs[0xFE] == 0x03 && !r.pca(5).allcall);
  // Coil on unit 5 channel 3, direction 1, duty 2048 -> half period; unit 2 ch 15 full on.
  CHECK(r.set(5, 3, 1, 2048).cmd == (CMD_SET_COILS | 0x80));
  CHECK(r.set(2, 15, 0, 4095).cmd == (CMD_SET_COILS | 0x80));
  CHECK(r.pca(5).duty4096(3) == 0);  // staged only
  CHECK(r.cmd(CMD_APPLY).cmd == (CMD_APPLY | 0x80));
  CHECK(r.pca(5).duty4096(3) == 2048 && r.sxd(5).level(3) == 1);
  CHECK(r.pca(2).duty4096(15) == 4096 && r.sxd(2).level(15) == 0);
  CHECK(r.pca(1).duty4096(15) == 0);  // same address 0x41.. other channel segment untouched
  CHECK(r.core.energised_count() == 2);
  uint8_t u5 = 5;
  Reply rd = r.cmd(CMD_READ_UNIT, &u5, 1);
  CHECK(rd.ok && rd.len == 32 && (rd.payload[6] | rd.payload[7] << 8) == (0x8000 | 2048));
  // Bad entries: nothing staged.
  uint8_t p[9] = {2, 5, 4, 0x10, 0x00, 9, 0, 0, 0};
  Reply bad = r.cmd(CMD_SET_COILS, p, 9);
  CHECK(bad.cmd == NAK && bad.payload[1] == ERR_BAD_ARG && r.core.staged(5, 4) == 0);
  uint8_t p2[5] = {1, 5, 4, 0x00, 0x70};  // bits 12..14 set
  CHECK(r.cmd(CMD_SET_COILS, p2, 5).payload[1] == ERR_BAD_ARG);
  uint8_t p3[4] = {1, 5, 4, 0};
  CHECK(r.cmd(CMD_SET_COILS, p3, 4).payload[1] == ERR_BAD_LENGTH);
  CHECK(r.cmd(CMD_ALL_OFF).cmd == (CMD_ALL_OFF | 0x80));
  CHECK(r.pca(5).duty4096(3) == 0 && r.pca(2).duty4096(15) == 0 && r.core.energised_count() == 0);
}

static void test_not_configured_and_bad_config() {
  Rig r;
  CHECK(r.set(0, 0, 1, 100).payload[1] == ERR_NOT_CONFIGURED);
  uint8_t p[21] = {0, 0xFF, 0, 0x70, 0x3E};  // PCA9685 at the All-Call address
  for (int c = 0; c < 16; ++c) p[5 + c] = (uint8_t)c;
  CHECK(r.cmd(CMD_CONFIG_UNIT, p, 21).payload[1] == ERR_BAD_ARG);
  p[3] = 0x40;
  p[6] = 0;  // pin 0 twice
  CHECK(r.cmd(CMD_CONFIG_UNIT, p, 21).payload[1] == ERR_BAD_ARG);
  p[6] = 1;
  // Root bus: the devices are behind the mux, so nobody answers 0x40.
  Reply nack = r.cmd(CMD_CONFIG_UNIT, p, 21);
  CHECK(nack.cmd == NAK && nack.payload[1] == ERR_I2C && !r.core.configured(0));
  CHECK(r.core.flags() & STATUS_I2C_FAULT);
}

static void test_reverse_order() {
  Rig r;
  r.config(0);
  r.set(0, 7, 1, 3000);
  r.cmd(CMD_APPLY);
  // Reverse the coil: the log must show duty 0, then PHASE, then the new duty.
  r.bus.log = false;
  long before = r.bus.writes;
  r.set(0, 7, 0, 1000);
  r.cmd(CMD_APPLY);
  CHECK(r.bus.writes - before == 4);  // mux select, zero, SX data, duty
  CHECK(r.pca(0).duty4096(7) == 1000 && r.sxd(0).level(7) == 0);
}

static void test_watchdog() {
  Rig r;
  r.config(0);
  r.set(0, 0, 1, 4095);
  r.cmd(CMD_APPLY);  // at t = 1000
  r.core.tick(1499);
  CHECK(r.pca(0).duty4096(0) == 4096);
  r.now = 1400;
  r.cmd(CMD_HEARTBEAT);
  r.core.tick(1899);
  CHECK(r.pca(0).duty4096(0) == 4096);
  r.core.tick(1900);
  CHECK(r.pca(0).duty4096(0) == 0 && r.core.energised_count() == 0);
  CHECK(r.core.flags() & STATUS_WATCHDOG_TRIPPED);
  // Wrap-around of the millisecond clock.
  Rig w;
  w.now = 0xFFFFFF00u;
  w.config(0);
  w.set(0, 1, 0, 100);
  w.cmd(CMD_APPLY);
  w.core.tick(0x000000F3u);  // 499 ms later, across the wrap
  CHECK(w.core.energised_count() == 1);
  w.core.tick(0x000000F4u);
  CHECK(w.core.energised_count() == 0);
}

static void test_sequence_window() {
  Rig r;
  r.config(0);
  Bytes f = make_frame(++r.seq, CMD_SET_COILS, (const uint8_t[]){1, 0, 2, 0x00, 0x01}, 5);
  Reply a = r.send_raw(f);
  uint16_t ok = r.core.frames_ok();
  Reply b = r.send_raw(f);  // lost-reply resend: same reply, not executed again
  CHECK(a.ok && b.ok && a.seq == b.seq && a.cmd == b.cmd && r.core.frames_ok() == ok);
  Bytes old = make_frame((uint8_t)(r.seq - 5), CMD_ALL_OFF, 0, 0);
  Reply s = r.send_raw(old);
  CHECK(s.cmd == NAK && s.payload[1] == ERR_STALE_SEQ);
  // HELLO is answered under any seq, tells the next seq, and leaves the window alone:
  // a replayed HELLO does not make old frames acceptable again.
  uint8_t last = r.seq;
  Reply h = r.send_raw(make_frame(7, CMD_HELLO, 0, 0));
  CHECK(h.cmd == (CMD_HELLO | 0x80) && h.seq == 7 && h.payload[7] == (uint8_t)(last + 1));
  CHECK(r.send_raw(old).payload[1] == ERR_STALE_SEQ);
  Reply next = r.send_raw(make_frame((uint8_t)(last + 1), CMD_HEARTBEAT, 0, 0));
  CHECK(next.cmd == (CMD_HEARTBEAT | 0x80));
}

static void test_i2c_fault_switches_off() {
  Rig r;
  r.config(0);
  r.config(1);
  r.set(0, 0, 1, 500);
  r.cmd(CMD_APPLY);
  r.set(1, 0, 1, 500);
  r.bus.fail_address = 0x41;
  Reply a = r.cmd(CMD_APPLY);
  CHECK(a.cmd == NAK && a.payload[1] == ERR_I2C);
  CHECK(r.pca(0).duty4096(0) == 0 && r.core.energised_count() == 0);
}

static void test_overflow() {
  Rig r;
  r.out.clear();
  for (int i = 0; i < 1000; ++i) r.core.receive(0x55, r.now);
  r.core.receive(0, r.now);
  Reply t = parse_reply(r.out.buf, r.out.len);
  CHECK(t.ok && t.cmd == NAK && t.payload[1] == ERR_TOO_LONG);
}

// ---- fuzzing -------------------------------------------------------------------------

static uint32_t rng_state = 0x9E3779B9u;
static uint32_t rnd() {
  rng_state ^= rng_state << 13;
  rng_state ^= rng_state >> 17;
  rng_state ^= rng_state << 5;
  return rng_state;
}

struct Snapshot {
  uint16_t active[MAX_UNITS][CHANNELS];
  int duty[MAX_UNITS][CHANNELS];
};

static Snapshot snap(Rig& r) {
  Snapshot s;
  for (int u = 0; u < MAX_UNITS; ++u)
    for (int c = 0; c < CHANNELS; ++c) {
      s.active[u][c] = r.core.active(u, c);
      s.duty[u][c] = r.pca(u).duty4096(c);
    }
  return s;
}

static bool same_or_off(const Snapshot& a, const Snapshot& b) {
  bool same = memcmp(a.active, b.active, sizeof a.active) == 0 && memcmp(a.duty, b.duty, sizeof a.duty) == 0;
  bool off = true;
  for (int u = 0; u < MAX_UNITS; ++u)
    for (int c = 0; c < CHANNELS; ++c) off = off && b.duty[u][c] == 0;
  return same || off;
}

static long fuzz(long n_frames) {
  Rig r;
  for (uint8_t u = 0; u < 8; ++u) r.config(u);
  Bytes last_good;
  long rejected = 0, done = 0, replays = 0;
  for (long i = 0; i < n_frames; ++i) {
    // Keep a real pattern on so "unchanged" is a strong claim.
    if (i % 50 == 0) {
      r.set((uint8_t)(rnd() % 8), (uint8_t)(rnd() % 16), (int)(rnd() & 1), (uint16_t)(rnd() % 4096));
      last_good = make_frame(++r.seq, CMD_APPLY, 0, 0);
      r.send_raw(last_good);
    }
    Snapshot before = snap(r);
    uint16_t bad_before = r.core.frames_bad();
    Bytes f;
    int kind = (int)(rnd() % 4);
    if (kind == 0) {  // random bytes, optionally with the delimiter
      int len = 1 + (int)(rnd() % 300);
      for (int k = 0; k < len; ++k) f.b[k] = (uint8_t)(rnd() | 1);
      f.n = (uint16_t)len;
      f.b[f.n++] = 0;
    } else if (kind == 1 || kind == 2) {  // truncated or bit-flipped valid frame
      uint8_t payload[9] = {2, (uint8_t)(rnd() % 8), (uint8_t)(rnd() % 16), (uint8_t)rnd(), (uint8_t)(rnd() & 0x8F),
                            (uint8_t)(rnd() % 8), (uint8_t)(rnd() % 16), (uint8_t)rnd(), (uint8_t)(rnd() & 0x8F)};
      uint8_t cmd = (uint8_t)(1 + rnd() % 8);
      Bytes good = make_frame((uint8_t)(r.seq + 1), cmd, payload, (cmd == CMD_SET_COILS) ? 9 : 0);
      f = good;
      if (kind == 1) {
        f.n = (uint16_t)(1 + rnd() % (good.n - 2));
        f.b[f.n++] = 0;
      } else {
        int nflip = 1 + (int)(rnd() % 3);
        for (int k = 0; k < nflip; ++k) f.b[rnd() % (good.n - 1)] ^= (uint8_t)(1u << (rnd() % 8));
        if (memcmp(f.b, good.b, f.n) == 0) f.b[0] ^= 0x01;  // two flips of one bit cancelled
      }
    } else {  // replay of the last accepted frame
      f = last_good;
      ++replays;
    }
    r.out.clear();
    for (uint16_t k = 0; k < f.n; ++k) r.core.receive(f.b[k], r.now);
    Snapshot after = snap(r);
    CHECK(same_or_off(before, after));
    if (kind != 3) {
      // Every damaged frame is rejected (CRC-16 detects all 1-3 bit errors in
      // frames this short; a flip to 0x00 splits it into two bad frames).
      bool rejected_now = r.core.frames_bad() > bad_before;
      if (rejected_now) ++rejected;
      else if (getenv("FUZZ_DEBUG")) {
        printf("accepted kind %d len %d:", kind, f.n);
        for (int k = 0; k < f.n; ++k) printf(" %02x", f.b[k]);
        printf("\n");
      }
    }
    ++done;
    r.now += 1;
  }
  printf("fuzz: %ld frames (%ld replays), %ld rejected\n", done, replays, rejected);
  CHECK(rejected == done - replays);
  return done;
}

// ---- current limits --------------------------------------------------------------------

static uint32_t le(const uint8_t* p, int bytes) {
  uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= (uint32_t)p[i] << (8 * i);
  return v;
}

static Reply set_limits(Rig& r, uint16_t coil, uint32_t total) {
  const uint8_t p[6] = {(uint8_t)coil, (uint8_t)(coil >> 8), (uint8_t)total, (uint8_t)(total >> 8),
                        (uint8_t)(total >> 16), (uint8_t)(total >> 24)};
  return r.cmd(CMD_LIMITS, p, 6);
}

static bool limits_reply(const Reply& q, uint16_t coil, uint32_t total) {
  return q.ok && q.cmd == (CMD_LIMITS | 0x80) && q.len == 12 && le(q.payload, 2) == coil && le(q.payload + 2, 4) == total &&
         le(q.payload + 6, 2) == CEILING_COIL_DUTY && le(q.payload + 8, 4) == CEILING_TOTAL_DUTY;
}

static bool is_nak(const Reply& q, uint8_t cmd, uint8_t code) {
  return q.ok && q.cmd == NAK && q.len == 2 && q.payload[0] == cmd && q.payload[1] == code;
}

static void test_limit_configuration_stays_under_the_ceiling() {
  Rig r;
  // The ceiling is the shipped hardware's 60 A supply at 1 A per full duty: 60 * 4095 counts.
  CHECK(CEILING_COIL_DUTY == 4095 && CEILING_TOTAL_DUTY == 245700UL);
  CHECK(limits_reply(r.cmd(CMD_LIMITS), 4095, 245700));  // boot: limits = ceilings
  CHECK(is_nak(set_limits(r, 4096, 1000), CMD_LIMITS, ERR_BAD_ARG));
  CHECK(is_nak(set_limits(r, 100, 245701), CMD_LIMITS, ERR_BAD_ARG));
  CHECK(r.core.max_coil_duty() == 4095 && r.core.max_total_duty() == 245700);  // refused: unchanged
  CHECK(limits_reply(set_limits(r, 2000, 3000), 2000, 3000));
  CHECK(limits_reply(r.cmd(CMD_LIMITS), 2000, 3000));
  CHECK(limits_reply(set_limits(r, 4095, 245700), 4095, 245700));  // back up to the ceiling, not past it
  CHECK(is_nak(set_limits(r, 4095, 0xFFFFFFFFu), CMD_LIMITS, ERR_BAD_ARG));
  const uint8_t five[5] = {0};
  CHECK(is_nak(r.cmd(CMD_LIMITS, five, 5), CMD_LIMITS, ERR_BAD_LENGTH));
  CHECK(r.core.max_coil_duty() == 4095 && r.core.max_total_duty() == 245700);
}

static void test_over_limit_frames_change_nothing() {
  Rig r;
  r.config(0);
  r.config(1);
  CHECK(limits_reply(set_limits(r, 2000, 3000), 2000, 3000));
  // At both limits (one coil at 2000, total 3000): applied.
  CHECK(r.set(0, 0, 1, 2000).cmd == (CMD_SET_COILS | 0x80));
  CHECK(r.set(1, 5, 0, 1000).cmd == (CMD_SET_COILS | 0x80));
  CHECK(r.cmd(CMD_APPLY).cmd == (CMD_APPLY | 0x80));
  CHECK(r.pca(0).duty4096(0) == 2000 && r.pca(1).duty4096(5) == 1000 && r.core.energised_count() == 2);
  // One coil over: the whole frame is refused, its good entry is not staged, no I2C write.
  long writes = r.bus.writes;
  const uint8_t p[9] = {2, 0, 1, 0xF4, 0x01, 0, 2, 0xD1, 0x07};  // (0, 1) duty 500, (0, 2) duty 2001
  CHECK(is_nak(r.cmd(CMD_SET_COILS, p, 9), CMD_SET_COILS, ERR_OVER_LIMIT));
  CHECK(r.core.staged(0, 1) == 0 && r.core.staged(0, 2) == 0 && r.bus.writes == writes);
  // Every coil within its limit, but 2000 + 1001 = 3001 in total: APPLY refused before any register write,
  // the staged pattern dropped, the coils keep the applied one.
  CHECK(r.set(1, 5, 1, 1001).cmd == (CMD_SET_COILS | 0x80));
  Snapshot before = snap(r);
  uint8_t sx_before[256];
  memcpy(sx_before, r.sxd(1).regs, sizeof sx_before);
  CHECK(is_nak(r.cmd(CMD_APPLY), CMD_APPLY, ERR_OVER_LIMIT));
  Snapshot after = snap(r);
  CHECK(r.bus.writes == writes && memcmp(&before, &after, sizeof before) == 0);
  CHECK(memcmp(sx_before, r.sxd(1).regs, sizeof sx_before) == 0 && r.sxd(1).level(5) == 0);
  CHECK(r.core.staged(1, 5) == 1000 && r.core.active(1, 5) == 1000);
  CHECK(r.cmd(CMD_APPLY).cmd == (CMD_APPLY | 0x80) && r.bus.writes == writes);  // nothing left to write
  // New limits switch every coil off: what is on was checked against the old ones.
  CHECK(limits_reply(set_limits(r, 1000, 245700), 1000, 245700));
  CHECK(r.core.energised_count() == 0 && r.pca(0).duty4096(0) == 0 && r.pca(1).duty4096(5) == 0);
}

static void test_every_coil_at_full_duty_is_refused() {
  // The case: all coils at full duty (128 * 4095 counts) on the ceiling's 60 A.
  Rig r;
  for (uint8_t u = 0; u < 8; ++u) r.config(u);
  for (uint8_t u = 0; u < 8; ++u) {
    uint8_t p[1 + 4 * 16] = {16};
    for (uint8_t c = 0; c < 16; ++c) {
      p[1 + 4 * c] = u;
      p[2 + 4 * c] = c;
      p[3 + 4 * c] = 0xFF;
      p[4 + 4 * c] = 0x0F;  // duty 4095, per coil at the ceiling: staged
    }
    CHECK(r.cmd(CMD_SET_COILS, p, sizeof p).cmd == (CMD_SET_COILS | 0x80));
  }
  long writes = r.bus.writes;
  CHECK(is_nak(r.cmd(CMD_APPLY), CMD_APPLY, ERR_OVER_LIMIT));
  CHECK(r.bus.writes == writes && r.core.energised_count() == 0 && r.core.staged(7, 15) == 0);
  // 60 coils at full duty is exactly the ceiling: applied.
  for (uint8_t k = 0; k < 60; ++k) r.set((uint8_t)(k / 16), (uint8_t)(k % 16), 1, 4095);
  CHECK(r.cmd(CMD_APPLY).cmd == (CMD_APPLY | 0x80) && r.core.energised_count() == 60);
  CHECK(r.pca(3).duty4096(11) == 4096 && r.pca(3).duty4096(12) == 0);
  r.set(3, 12, 1, 1);  // one count more
  CHECK(is_nak(r.cmd(CMD_APPLY), CMD_APPLY, ERR_OVER_LIMIT) && r.core.energised_count() == 60);
}

int main(int argc, char** argv) {
  long n = argc > 1 ? atol(argv[1]) : 20000;
  test_crc_and_cobs();
  test_hello_and_status();
  test_set_apply_registers();
  test_not_configured_and_bad_config();
  test_reverse_order();
  test_watchdog();
  test_sequence_window();
  test_i2c_fault_switches_off();
  test_overflow();
  test_limit_configuration_stays_under_the_ceiling();
  test_over_limit_frames_change_nothing();
  test_every_coil_at_full_duty_is_refused();
  fuzz(n);
  printf("%d checks, %d failures\n", checks, failures);
  return failures ? 1 : 0;
}
