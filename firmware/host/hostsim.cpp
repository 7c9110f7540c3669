// Drive the firmware core from a script on stdin, for cross-checks from Python.
//
//   hostsim [--mux ADDR] [--dev KIND:ADDR:CHANNEL ...]   (hex addresses, CHANNEL -1 = root)
//
// Script lines:   R <hex bytes>   receive bytes at the current time
//                 T <ms>          set the clock and run the watchdog
// Output lines:   I <addr> <hex>  every I2C write, in order
//                 O <hex>         bytes sent back after each R line
//                 A <unit> <16 hex values>  applied coil values at the end
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../coilbot/src/core/coilbot_core.h"
#include "fake_bus.h"

using namespace coilbot;

int main(int argc, char** argv) {
  FakeBus bus;
  bus.log = true;
  for (int i = 1; i < argc; ++i) {
    if (!strcmp(argv[i], "--mux") && i + 1 < argc) {
      bus.mux_address = (int)strtol(argv[++i], 0, 16);
    } else if (!strcmp(argv[i], "--dev") && i + 1 < argc) {
      char kind;
      unsigned addr;
      int ch;
      if (sscanf(argv[++i], "%c:%x:%d", &kind, &addr, &ch) != 3) {
        fprintf(stderr, "hostsim: bad --dev %s (want KIND:ADDR:CHANNEL)\n", argv[i]);
        return 2;
      }
      bus.add(kind, (uint8_t)addr, ch);
    } else {
      fprintf(stderr, "hostsim: unknown argument %s\n", argv[i]);
      return 2;
    }
  }
  CaptureOutput out;
  static Core core(bus, out);
  core.boot();
  uint32_t now = 0;
  static char line[1 << 16];
  while (fgets(line, sizeof line, stdin)) {
    if (line[0] == 'T') {
      now = (uint32_t)strtoul(line + 2, 0, 10);
      core.tick(now);
    } else if (line[0] == 'R') {
      out.clear();
      for (char* p = line + 2; p[0] && p[1] && p[0] != '\n'; p += 2) {
        char h[3] = {p[0], p[1], 0};
        core.receive((uint8_t)strtoul(h, 0, 16), now);
      }
      printf("O ");
      for (uint16_t i = 0; i < out.len; ++i) printf("%02x", out.buf[i]);
      printf("\n");
    }
  }
  for (int u = 0; u < MAX_UNITS; ++u) {
    printf("A %d", u);
    for (int c = 0; c < CHANNELS; ++c) printf(" %04x", core.active(u, c));
    printf("\n");
  }
  return 0;
}
