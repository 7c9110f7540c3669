// Run the ATmega328P build under simavr and talk to it over the simulated UART.
//
//   simavr_harness build/coilbot.elf
//
// The harness plays the host (frames built with the same core's CRC/COBS) and the
// I2C chips (it acknowledges the 8x8 map's addresses on the root bus and logs
// every byte written).  Checks, in simulated time at 16 MHz:
//   1. HELLO gets the HELLO reply (protocol 1, 8 units, 500 ms watchdog);
//   2. CONFIG_UNIT unit 0, SET_COILS (unit 0, ch 3, dir 1, duty 1000), APPLY are
//      acknowledged, and the PCA9685 at 0x40 receives LED3 = [0x12 00 00 e8 03];
//   3. LIMITS reports the compile-time ceilings (4095 per coil, 245700 in total),
//      refuses limits above them, and sets 1500 per coil / 2500 in total;
//   4. a SET_COILS entry over the per-coil limit and an APPLY over the total
//      are NAKed OVER_LIMIT with no TWI traffic at all; a pattern at both
//      limits is applied (LED4 = [0x16 00 00 dc 05]);
//   5. with no further frames the firmware writes ALL_LED_OFF to 0x40 between
//      499 and 510 ms after the last frame (the watchdog), and STATUS then
//      reports the watchdog flag.
// Prints one "simavr:" line per step and exits 0 when every check passed.
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "avr_twi.h"
#include "avr_uart.h"
#include "sim_avr.h"
#include "sim_elf.h"
#include "sim_io.h"
#include "sim_irq.h"

#include "../coilbot/src/core/coilbot_core.h"

using namespace coilbot;

static avr_t* avr;
static avr_irq_t* uart_in;
static avr_irq_t* twi_in;
static uint8_t rx[4096];
static int rx_len = 0;
static const double HZ = 16e6;

// I2C: acknowledged addresses and a log of writes (address, bytes).
static const uint8_t ACKED[] = {0x40, 0x41, 0x42, 0x43, 0x3E, 0x3F, 0x70, 0x71};
struct I2CWrite {
  uint8_t addr;
  uint8_t data[8];
  uint8_t len;
  avr_cycle_count_t cycle;
};
static I2CWrite twi_log[4096];
static int twi_n = 0;
static int cur = -1;
static avr_cycle_count_t last_sent_cycle = 0;  // when the last byte was put on the UART

static void uart_out_hook(avr_irq_t*, uint32_t value, void*) {
  if (rx_len < (int)sizeof rx) rx[rx_len++] = (uint8_t)value;
}

static void twi_out_hook(avr_irq_t*, uint32_t value, void*) {
  avr_twi_msg_irq_t v;
  v.u.v = value;
  if (getenv("SIMAVR_DEBUG"))
    fprintf(stderr, "twi msg %02x addr %02x data %02x twsr %02x cycle %llu\n", v.u.twi.msg, v.u.twi.addr, v.u.twi.data,
            avr->data[0xB9], (unsigned long long)avr->cycle);
  if (v.u.twi.msg & TWI_COND_STOP) cur = -1;
  // simavr's master announces the address with the START message (ADDR on newer versions).
  if (v.u.twi.msg & (TWI_COND_START | TWI_COND_ADDR)) {
    cur = -1;
    uint8_t a = (uint8_t)(v.u.twi.addr >> 1);
    bool ack = false;
    for (uint8_t x : ACKED) ack = ack || x == a;
    if (ack && !(v.u.twi.addr & 1) && twi_n < 4096) {
      cur = twi_n++;
      twi_log[cur].addr = a;
      twi_log[cur].len = 0;
      twi_log[cur].cycle = avr->cycle;
      avr_raise_irq(twi_in, avr_twi_irq_msg(TWI_COND_ACK, v.u.twi.addr, 1));
    }
  }
  if ((v.u.twi.msg & TWI_COND_WRITE) && cur >= 0) {
    if (twi_log[cur].len < 8) twi_log[cur].data[twi_log[cur].len++] = v.u.twi.data;
    avr_raise_irq(twi_in, avr_twi_irq_msg(TWI_COND_ACK, v.u.twi.addr, 1));
  }
}

static void run_cycles(avr_cycle_count_t n) {
  avr_cycle_count_t end = avr->cycle + n;
  while (avr->cycle < end) {
    int state = avr_run(avr);
    if (state == cpu_Done || state == cpu_Crashed) {
      fprintf(stderr, "simavr: CPU stopped (state %d)\n", state);
      exit(1);
    }
  }
}

static void send_frame(uint8_t seq, uint8_t cmd, const uint8_t* payload, uint8_t len) {
  uint8_t raw[64], enc[80];
  raw[0] = seq;
  raw[1] = cmd;
  for (uint8_t i = 0; i < len; ++i) raw[2 + i] = payload[i];
  uint16_t crc = crc16_ccitt(raw, 2 + len);
  raw[2 + len] = (uint8_t)(crc >> 8);
  raw[3 + len] = (uint8_t)crc;
  uint16_t n = cobs_encode(raw, 4 + len, enc);
  enc[n++] = 0;
  for (uint16_t i = 0; i < n; ++i) {
    avr_raise_irq(uart_in, enc[i]);
    last_sent_cycle = avr->cycle;
    run_cycles(2000);  // one byte at 115200 baud is ~1390 cycles
  }
}

// Wait (simulated) for one reply frame; decode it into seq/cmd/payload.
static bool await_reply(uint8_t* seq, uint8_t* cmd, uint8_t* payload, uint8_t* len) {
  for (int step = 0; step < 2000; ++step) {  // up to 20 ms
    for (int i = 0; i < rx_len; ++i) {
      if (rx[i] == 0) {
        uint8_t buf[128];
        memcpy(buf, rx, i);
        int16_t m = cobs_decode_inplace(buf, (uint16_t)i);
        memmove(rx, rx + i + 1, rx_len - i - 1);
        rx_len -= i + 1;
        if (m < 4) return false;
        uint16_t crc = (uint16_t)((buf[m - 2] << 8) | buf[m - 1]);
        if (crc16_ccitt(buf, (uint16_t)(m - 2)) != crc) return false;
        *seq = buf[0];
        *cmd = buf[1];
        *len = (uint8_t)(m - 4);
        memcpy(payload, buf + 2, *len);
        return true;
      }
    }
    run_cycles(160);
  }
  return false;
}

static uint32_t le(const uint8_t* p, int bytes) {
  uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v |= (uint32_t)p[i] << (8 * i);
  return v;
}

static bool wrote(int from, uint8_t addr, const uint8_t* want, uint8_t len) {
  for (int i = from; i < twi_n; ++i)
    if (twi_log[i].addr == addr && twi_log[i].len == len && !memcmp(twi_log[i].data, want, len)) return true;
  return false;
}

static int failures = 0;
static void check(bool ok, const char* what) {
  printf("simavr: %s %s\n", ok ? "ok  " : "FAIL", what);
  if (!ok) ++failures;
}

int main(int argc, char** argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: simavr_harness FIRMWARE.elf\n");
    return 2;
  }
  elf_firmware_t fw;
  memset(&fw, 0, sizeof fw);
  if (elf_read_firmware(argv[1], &fw) != 0) {
    fprintf(stderr, "simavr: cannot read %s\n", argv[1]);
    return 2;
  }
  avr = avr_make_mcu_by_name("atmega328p");
  if (!avr) return 2;
  avr_init(avr);
  avr_load_firmware(avr, &fw);
  avr->frequency = (uint32_t)HZ;
  avr->log = 0;

  uint32_t flags = 0;
  avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('0'), &flags);
  flags &= ~AVR_UART_FLAG_STDIO;
  avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('0'), &flags);
  uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT), uart_out_hook, 0);
  twi_in = avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT);
  avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), twi_out_hook, 0);

  run_cycles((avr_cycle_count_t)(0.01 * HZ));  // boot

  uint8_t seq, cmd, p[64], len;
  send_frame(1, CMD_HELLO, 0, 0);
  bool got = await_reply(&seq, &cmd, p, &len);
  check(got && seq == 1 && cmd == (CMD_HELLO | REPLY_BIT) && len == 8 && p[0] == PROTOCOL_VERSION && p[4] == 8 &&
            (p[5] | p[6] << 8) == 500,
        "HELLO -> protocol 1, 8 units, 500 ms watchdog");

  uint8_t cfg[21] = {0, NO_MUX, 0, 0x40, 0x3E};
  for (int c = 0; c < 16; ++c) cfg[5 + c] = (uint8_t)c;
  send_frame(2, CMD_CONFIG_UNIT, cfg, 21);
  got = await_reply(&seq, &cmd, p, &len);
  if (getenv("SIMAVR_DEBUG")) fprintf(stderr, "config reply got %d cmd %02x p %02x %02x\n", got, cmd, p[0], p[1]);
  check(got && seq == 2 && cmd == (CMD_CONFIG_UNIT | REPLY_BIT), "CONFIG_UNIT 0 (PCA9685 0x40, SX1509 0x3E) acknowledged over TWI");

  const uint8_t query_ok[12] = {0xFF, 0x0F, 0xC4, 0xBF, 0x03, 0x00, 0xFF, 0x0F, 0xC4, 0xBF, 0x03, 0x00};
  send_frame(3, CMD_LIMITS, 0, 0);
  bool lim = await_reply(&seq, &cmd, p, &len) && cmd == (CMD_LIMITS | REPLY_BIT) && len == 12 && !memcmp(p, query_ok, 12);
  const uint8_t too_high[6] = {0x00, 0x10, 0x10, 0x00, 0x00, 0x00};  // 4096 per coil
  send_frame(4, CMD_LIMITS, too_high, 6);
  lim = lim && await_reply(&seq, &cmd, p, &len) && cmd == NAK && p[0] == CMD_LIMITS && p[1] == ERR_BAD_ARG;
  const uint8_t lower[6] = {0xDC, 0x05, 0xC4, 0x09, 0x00, 0x00};  // 1500 per coil, 2500 in total
  send_frame(5, CMD_LIMITS, lower, 6);
  lim = lim && await_reply(&seq, &cmd, p, &len) && cmd == (CMD_LIMITS | REPLY_BIT) && len == 12 &&
        le(p, 2) == 1500 && le(p + 2, 4) == 2500 && le(p + 6, 2) == 4095 && le(p + 8, 4) == 245700;
  check(lim, "LIMITS: ceilings 4095 / 245700, 4096 per coil refused, 1500 / 2500 set");

  uint16_t v = 0x8000 | 1000;
  uint8_t set[5] = {1, 0, 3, (uint8_t)v, (uint8_t)(v >> 8)};
  send_frame(6, CMD_SET_COILS, set, 5);
  bool ok = await_reply(&seq, &cmd, p, &len) && cmd == (CMD_SET_COILS | REPLY_BIT);
  int before = twi_n;
  send_frame(7, CMD_APPLY, 0, 0);
  ok = ok && await_reply(&seq, &cmd, p, &len) && seq == 7 && cmd == (CMD_APPLY | REPLY_BIT);
  const uint8_t led3[5] = {0x12, 0x00, 0x00, 0xE8, 0x03};
  check(ok && wrote(before, 0x40, led3, 5), "SET_COILS + APPLY -> PCA9685 0x40 LED3 = 12 00 00 e8 03 (duty 1000)");

  before = twi_n;
  const uint8_t coil_over[5] = {1, 0, 4, 0xDD, 0x05};  // ch 4, duty 1501
  send_frame(8, CMD_SET_COILS, coil_over, 5);
  ok = await_reply(&seq, &cmd, p, &len) && cmd == NAK && p[0] == CMD_SET_COILS && p[1] == ERR_OVER_LIMIT;
  check(ok && twi_n == before, "SET_COILS over the per-coil limit -> NAK OVER_LIMIT, no TWI write");

  const uint8_t at_limit[5] = {1, 0, 4, 0xDC, 0x05};  // ch 4, duty 1500: 2500 in total
  send_frame(9, CMD_SET_COILS, at_limit, 5);
  ok = await_reply(&seq, &cmd, p, &len) && cmd == (CMD_SET_COILS | REPLY_BIT);
  send_frame(10, CMD_APPLY, 0, 0);
  ok = ok && await_reply(&seq, &cmd, p, &len) && cmd == (CMD_APPLY | REPLY_BIT);
  const uint8_t led4[5] = {0x16, 0x00, 0x00, 0xDC, 0x05};
  check(ok && wrote(before, 0x40, led4, 5), "APPLY at both limits -> LED4 = 16 00 00 dc 05 (duty 1500)");

  const uint8_t one_more[5] = {1, 0, 5, 0x01, 0x00};  // ch 5, duty 1: 2501 in total
  send_frame(11, CMD_SET_COILS, one_more, 5);
  ok = await_reply(&seq, &cmd, p, &len) && cmd == (CMD_SET_COILS | REPLY_BIT);
  before = twi_n;
  send_frame(12, CMD_APPLY, 0, 0);
  ok = ok && await_reply(&seq, &cmd, p, &len) && cmd == NAK && p[0] == CMD_APPLY && p[1] == ERR_OVER_LIMIT;
  check(ok && twi_n == before, "APPLY over the total limit -> NAK OVER_LIMIT, no TWI write");
  avr_cycle_count_t last_frame = last_sent_cycle;

  int mark = twi_n;
  run_cycles((avr_cycle_count_t)(0.6 * HZ));
  double off_ms = -1;
  for (int i = mark; i < twi_n; ++i) {
    const uint8_t want[5] = {0xFA, 0, 0, 0, 0x10};
    if (twi_log[i].addr == 0x40 && twi_log[i].len == 5 && !memcmp(twi_log[i].data, want, 5)) {
      off_ms = (double)(twi_log[i].cycle - last_frame) / HZ * 1000.0;
      break;
    }
  }
  printf("simavr: watchdog switched coils off %.2f ms after the last frame\n", off_ms);
  // 1 ms clock: the trip comes 499..501 ms after the frame, plus the loop latency.
  check(off_ms >= 499.0 && off_ms <= 510.0, "watchdog: ALL_LED_OFF 499..510 ms after the last frame");

  send_frame(13, CMD_STATUS, 0, 0);
  got = await_reply(&seq, &cmd, p, &len);
  check(got && cmd == (CMD_STATUS | REPLY_BIT) && len == 13 && (p[0] & STATUS_WATCHDOG_TRIPPED) && p[1] == 0,
        "STATUS after the watchdog: tripped flag, 0 coils energised");
  printf("simavr: %d failures, %d I2C writes, %.1f ms simulated\n", failures, twi_n, avr->cycle / HZ * 1000.0);
  return failures ? 1 : 0;
}
