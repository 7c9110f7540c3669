"""Register-level models of the I2C chips of a control unit.

Enough of each datasheet to check what the firmware writes: the PCA9685
(16-channel 12-bit PWM), the SX1509 (16-pin I/O expander) and the TCA9548A
(8-channel I2C multiplexer), on a bus that acknowledges a write only when a
device with that address is reachable.
"""

from __future__ import annotations

import numpy as np

# PCA9685 registers (datasheet section 7.3)
PCA_MODE1, PCA_MODE2, PCA_LED0, PCA_ALL_LED, PCA_PRE_SCALE = 0x00, 0x01, 0x06, 0xFA, 0xFE
PCA_MODE1_SLEEP, PCA_MODE1_AI, PCA_MODE1_ALLCALL = 0x10, 0x20, 0x01
PCA_FULL = 0x10  # bit 4 of LEDn_ON_H / LEDn_OFF_H
# SX1509 registers
SX_DIR_B, SX_DIR_A, SX_DATA_B, SX_DATA_A, SX_RESET = 0x0E, 0x0F, 0x10, 0x11, 0x7D
GENERAL_CALL, SWRST = 0x00, 0x06


class PCA9685:
    """PWM driver: 256 registers, auto-increment when MODE1.AI is set."""

    def __init__(self, address: int):
        self.address = address
        self.power_on()

    def power_on(self) -> None:
        """Registers as at power-on: asleep, all outputs full off."""
        self.regs = np.zeros(256, dtype=np.uint8)
        self.regs[PCA_MODE1] = PCA_MODE1_SLEEP | PCA_MODE1_ALLCALL
        self.regs[PCA_MODE2] = 0x04
        self.regs[PCA_LED0 + 3 : PCA_LED0 + 64 : 4] = PCA_FULL  # every LEDn_OFF_H full off
        self.regs[PCA_ALL_LED + 3] = PCA_FULL
        self.regs[PCA_PRE_SCALE] = 0x1E
        self.regs[0x02:0x06] = (0xE2, 0xE4, 0xE8, 0xE0)  # SUBADR1..3, ALLCALLADR

    def answers(self, address: int) -> bool:
        """Whether the chip acknowledges ``address`` (its own, or the all-call address when enabled)."""
        allcall = bool(self.regs[PCA_MODE1] & PCA_MODE1_ALLCALL) and address == self.regs[0x05] >> 1
        return address == self.address or allcall

    def write(self, data: bytes) -> None:
        """An I2C write: the first byte selects the register, the rest fill it and the next ones."""
        if not data:
            return
        reg = data[0]
        for byte in data[1:]:
            self._write_reg(reg, byte)
            if self.regs[PCA_MODE1] & PCA_MODE1_AI:
                reg = (reg + 1) & 0xFF
                if reg == 0x46:  # after LED15_OFF_H the pointer rolls to MODE1
                    reg = 0x00

    def _write_reg(self, reg: int, byte: int) -> None:
        if reg == PCA_PRE_SCALE and not self.regs[PCA_MODE1] & PCA_MODE1_SLEEP:
            return  # PRE_SCALE is write-protected while the oscillator runs
        if 0xFA <= reg <= 0xFD:
            self.regs[PCA_LED0 + (reg - 0xFA) : PCA_LED0 + 64 : 4] = byte
        self.regs[reg] = byte

    def duties(self) -> np.ndarray:
        """Duty fractions of all 16 channels, shape (16,); same rules as :meth:`duty`."""
        if self.regs[PCA_MODE1] & PCA_MODE1_SLEEP:
            return np.zeros(16)
        r = self.regs[PCA_LED0 : PCA_LED0 + 64].astype(np.int64).reshape(16, 4)
        on, off = r[:, 0] | (r[:, 1] & 0x0F) << 8, r[:, 2] | (r[:, 3] & 0x0F) << 8
        out = ((off - on) % 4096) / 4096.0
        out[(r[:, 1] & PCA_FULL) != 0] = 1.0
        out[(r[:, 3] & PCA_FULL) != 0] = 0.0  # full-off wins
        return out

    def duty(self, channel: int) -> float:
        """Fraction of the PWM period channel ``channel`` is high (0..1)."""
        if self.regs[PCA_MODE1] & PCA_MODE1_SLEEP:
            return 0.0
        on_l, on_h, off_l, off_h = (int(v) for v in self.regs[PCA_LED0 + 4 * channel : PCA_LED0 + 4 * channel + 4])
        if off_h & PCA_FULL:
            return 0.0  # full-off wins over full-on (datasheet 7.3.3)
        if on_h & PCA_FULL:
            return 1.0
        on, off = on_l | (on_h & 0x0F) << 8, off_l | (off_h & 0x0F) << 8
        return ((off - on) % 4096) / 4096.0


class SX1509:
    """I/O expander: direction and data registers, software-reset sequence."""

    def __init__(self, address: int):
        self.address = address
        self.power_on()

    def power_on(self) -> None:
        """Registers as at power-on: every pin an input, outputs high."""
        self.regs = np.zeros(128, dtype=np.uint8)
        self.regs[[SX_DIR_B, SX_DIR_A, SX_DATA_B, SX_DATA_A]] = 0xFF
        self._reset_armed = False

    def answers(self, address: int) -> bool:
        """Whether the chip acknowledges ``address``."""
        return address == self.address

    def write(self, data: bytes) -> None:
        """An I2C write: the first byte selects the register, the rest fill it and the next ones."""
        if not data:
            return
        reg = data[0]
        for byte in data[1:]:
            if reg == SX_RESET:
                if self._reset_armed and byte == 0x34:
                    self.power_on()
                    reg += 1
                    continue
                self._reset_armed = byte == 0x12
            elif reg < 128:
                self.regs[reg] = byte
            reg = (reg + 1) & 0xFF

    def levels(self) -> np.ndarray:
        """Output levels of pins 0..15, shape (16,) int; inputs read 0."""
        bits = np.arange(16)
        data = np.where(bits < 8, self.regs[SX_DATA_A], self.regs[SX_DATA_B]).astype(np.int64)
        direction = np.where(bits < 8, self.regs[SX_DIR_A], self.regs[SX_DIR_B]).astype(np.int64)
        mask = 1 << (bits % 8)
        return ((data & mask) != 0) & ((direction & mask) == 0)

    def level(self, pin: int) -> int:
        """Output level of ``pin`` (0..15); an input pin reads as 0 (PHASE pull-down)."""
        bank_dir, bank_data = (SX_DIR_A, SX_DATA_A) if pin < 8 else (SX_DIR_B, SX_DATA_B)
        bit = 1 << (pin % 8)
        if self.regs[bank_dir] & bit:
            return 0
        return int(bool(self.regs[bank_data] & bit))


class TCA9548A:
    """I2C multiplexer: one control byte, bit k connects downstream channel k."""

    def __init__(self, address: int):
        self.address = address
        self.control = 0

    def answers(self, address: int) -> bool:
        """Whether the multiplexer acknowledges ``address``."""
        return address == self.address

    def write(self, data: bytes) -> None:
        """An I2C write: the last byte selects the open channels."""
        if data:
            self.control = data[-1]


class I2CBus:
    """A root bus with optional devices behind one multiplexer.

    :meth:`write` returns the acknowledge bit: True when at least one device
    reachable now (root bus, or an enabled mux channel) answers the address.
    """

    def __init__(self, root=(), mux: TCA9548A | None = None, channels: dict[int, list] | None = None, *,
                 record: bool = False):
        self.root = list(root)
        self.mux = mux
        self.channels = {k: list(v) for k, v in (channels or {}).items()}
        # Every write as (address, data) when ``record``; off by default so a long-running
        # virtual board does not grow without bound.
        self.log: list[tuple[int, bytes]] | None = [] if record else None

    def reachable(self):
        """The devices on the bus now: the root ones, plus those behind the open multiplexer channels."""
        devices = list(self.root)
        if self.mux is not None:
            devices.append(self.mux)
            for ch, devs in self.channels.items():
                if self.mux.control & (1 << ch):
                    devices.extend(devs)
        return devices

    def write(self, address: int, data: bytes) -> bool:
        """One I2C write to ``address``; whether any device acknowledged it."""
        if self.log is not None:
            self.log.append((address, bytes(data)))
        devices = self.reachable()
        if address == GENERAL_CALL:
            if bytes(data) == bytes([SWRST]):
                for d in devices:
                    if isinstance(d, PCA9685):
                        d.power_on()
            return True
        hit = [d for d in devices if d.answers(address)]
        for d in hit:
            d.write(bytes(data))
        return bool(hit)
