#ifndef COILBOT_WDT_STUB_H
#define COILBOT_WDT_STUB_H
#define WDTO_1S 6
extern int wdt_enabled, wdt_resets;
inline void wdt_disable() { wdt_enabled = 0; }
inline void wdt_enable(int t) { wdt_enabled = t; }
inline void wdt_reset() { ++wdt_resets; }
#endif
