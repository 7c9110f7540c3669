// Bare-metal ATmega328P (Arduino Uno) build of the coilbot firmware, no Arduino core:
// USART0 at 115200 baud (interrupt-driven receive ring), TWI master at 100 kHz with
// bounded waits, Timer1 millisecond clock, hardware watchdog as a last resort.
// The same core runs in the Arduino sketch (firmware/coilbot/coilbot.ino).
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/wdt.h>
#include <util/twi.h>

#include "../coilbot/src/core/coilbot_core.h"

// avr-g++ has no libsupc++: the core's pure virtual interfaces need this symbol.
extern "C" void __cxa_pure_virtual() {
  for (;;) {
  }
}

// A watchdog reset leaves WDRF set and the watchdog running: clear both before main.
extern "C" void wdt_init() __attribute__((naked, used, section(".init3")));
extern "C" void wdt_init() {
  MCUSR = 0;
  wdt_disable();
}

namespace {

volatile uint32_t g_millis = 0;
const uint8_t RX_SIZE = 128;  // power of two
volatile uint8_t g_rx[RX_SIZE];
volatile uint8_t g_rx_head = 0, g_rx_tail = 0;

uint32_t millis() {
  uint8_t s = SREG;
  cli();
  uint32_t m = g_millis;
  SREG = s;
  return m;
}

void uart_init() {
  UCSR0A = _BV(U2X0);
  UBRR0 = 16;  // 16 MHz / (8 * (16 + 1)) = 117647 baud, -2.1 % like the Arduino core
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);  // 8N1
}

void uart_put(uint8_t b) {
  while (!(UCSR0A & _BV(UDRE0))) {
  }
  UDR0 = b;
}

bool uart_get(uint8_t* b) {
  if (g_rx_head == g_rx_tail) return false;
  *b = g_rx[g_rx_tail];
  g_rx_tail = (uint8_t)((g_rx_tail + 1) & (RX_SIZE - 1));
  return true;
}

void timer_init() {
  TCCR1A = 0;
  TCCR1B = _BV(WGM12) | _BV(CS11) | _BV(CS10);  // CTC, clk/64
  OCR1A = 249;                                   // 16 MHz / 64 / 250 = 1 kHz
  TIMSK1 = _BV(OCIE1A);
}

// Bounded wait for TWINT; a stuck bus must not hang the protocol or the watchdog logic.
bool twi_wait() {
  for (uint16_t i = 0; i < 20000; ++i)
    if (TWCR & _BV(TWINT)) return true;
  return false;
}

void twi_stop() {
  TWCR = _BV(TWINT) | _BV(TWEN) | _BV(TWSTO);
  for (uint16_t i = 0; i < 2000 && (TWCR & _BV(TWSTO)); ++i) {
  }
}

class AvrTwi : public coilbot::I2CBus {
 public:
  void init() {
    TWSR = 0;   // prescaler 1
    TWBR = 72;  // 16 MHz / (16 + 2 * 72) = 100 kHz
    TWCR = _BV(TWEN);
  }
  bool write(uint8_t address, const uint8_t* data, uint8_t len) override {
    TWCR = _BV(TWINT) | _BV(TWSTA) | _BV(TWEN);
    if (!twi_wait() || (TW_STATUS != TW_START && TW_STATUS != TW_REP_START)) return fail();
    TWDR = (uint8_t)(address << 1);  // write
    TWCR = _BV(TWINT) | _BV(TWEN);
    // Real silicon reports 0x18 (SLA+W ACK); simavr 1.6 reports 0x28 (data ACK) for
    // the address byte.  Both mean "acknowledged"; a NACK (0x20) is still a failure.
    if (!twi_wait() || (TW_STATUS != TW_MT_SLA_ACK && TW_STATUS != TW_MT_DATA_ACK)) return fail();
    for (uint8_t i = 0; i < len; ++i) {
      TWDR = data[i];
      TWCR = _BV(TWINT) | _BV(TWEN);
      if (!twi_wait() || TW_STATUS != TW_MT_DATA_ACK) return fail();
    }
    twi_stop();
    return true;
  }

 private:
  bool fail() {
    twi_stop();
    return false;
  }
};

class UartOut : public coilbot::Output {
 public:
  void write(const uint8_t* data, uint16_t len) override {
    for (uint16_t i = 0; i < len; ++i) uart_put(data[i]);
  }
};

AvrTwi g_twi;
UartOut g_out;
coilbot::Core g_core(g_twi, g_out);

}  // namespace

ISR(TIMER1_COMPA_vect) { ++g_millis; }

ISR(USART_RX_vect) {
  uint8_t b = UDR0;
  uint8_t next = (uint8_t)((g_rx_head + 1) & (RX_SIZE - 1));
  if (next != g_rx_tail) {  // full: drop the byte; the frame's CRC fails and the host resends
    g_rx[g_rx_head] = b;
    g_rx_head = next;
  }
}

int main() {
  uart_init();
  timer_init();
  g_twi.init();
  sei();
  wdt_enable(WDTO_1S);
  g_core.boot();
  for (;;) {
    wdt_reset();
    uint8_t b;
    while (uart_get(&b)) g_core.receive(b, millis());
    g_core.tick(millis());
  }
}
