"""cocotb bus-functional models of the kit's LTC6912-1 preamp, LTC1407A-1 ADC and LTC2624 DAC.

Each model records its pins' edges (`Recorder`), decodes what the chip would see, checks the
datasheet timing with `timing` at the end of every word / conversion and keeps the violations in
`errors` (a test asserts it is empty). The ADC model also drives SDO: high impedance outside the
data bits, 'x' from 4 ns (hold) to 8 ns (valid) after each SCK falling edge, so a driver that
samples in the wrong window reads 'x'.
"""

from __future__ import annotations

import cocotb
from cocotb import simulator
from cocotb.simtime import get_sim_time
from cocotb.triggers import FallingEdge, RisingEdge, Timer
from cocotb.types import Logic

from bfm import timing

# LTC6912-1 gain codes (UG230 Table 10-2; the amplifier inverts): code -> gain
AMP_GAINS = {0: 0, 1: -1, 2: -2, 3: -5, 4: -10, 5: -20, 6: -50, 7: -100}
V_REF = 1.65      # UG230 eq. 10-1: D = GAIN (V_IN - 1.65 V) / 1.25 V * 8192
V_SPAN = 1.25


_NO_DELAY = 3      # GPI set action: write now (from a bare simulator callback)


def now_ns() -> float:
    return float(get_sim_time("ns"))


def _v(sig) -> str:
    return str(sig.value).lower()


class Recorder:
    """(t_ns, value) transitions of one pin, starting with its value when recording began.

    A bare simulator value-change callback (re-armed on every change) instead of a coroutine: the
    scheduler's round trip per edge is what makes 10,000-transfer runs slow, and recording
    needs no scheduling.
    """

    def __init__(self, sig):
        self.sig = sig
        self._h = sig._handle
        self._ns_per_step = 10.0 ** (simulator.get_precision() + 9)
        self.wave = [(now_ns(), _v(sig))]
        self._arm()

    def _arm(self):
        simulator.register_value_change_callback(self._h, self._changed, simulator.VALUE_CHANGE)

    def _changed(self):
        hi, lo = simulator.get_sim_time()
        self.wave.append((((hi << 32) | lo) * self._ns_per_step, self._h.get_signal_val_binstr().lower()))
        self._arm()


def adc_code(v_in: float, gain: int) -> int:
    """UG230 eq. 10-1, rounded and clipped to 14-bit two's complement."""
    d = round(gain * (v_in - V_REF) / V_SPAN * 8192)
    return max(-8192, min(8191, d))


class SpiWordSlave:
    """Common part of the preamp and DAC: words framed by an active-low CS, checked on CS rising."""

    spec: timing.SpiSlaveTiming

    def __init__(self, cs, sck, sdi):
        self.cs, self.sck, self.sdi = Recorder(cs), Recorder(sck), Recorder(sdi)
        self.errors: list[str] = []
        self.words: list[list[int]] = []
        self._t_prev_rise = None
        cocotb.start_soon(self._run(cs))

    async def _run(self, cs):
        while True:
            await FallingEdge(cs)
            t_fall = now_ns()
            await RisingEdge(cs)
            t_rise = now_ns()
            await Timer(1, "ns")                 # let every recorder log this timestep
            bits, bad = timing.check_spi_word(self.spec, self.cs.wave, self.sck.wave, self.sdi.wave,
                                              t_fall, t_rise, self._t_prev_rise)
            self._t_prev_rise = t_rise
            self.errors += bad
            self.words.append(bits)
            self.on_word(bits, t_rise)

    def on_word(self, bits, t):
        raise NotImplementedError


def _bits_to_int(bits) -> int:
    v = 0
    for b in bits:
        v = (v << 1) | b
    return v


class Ltc6912(SpiWordSlave):
    """LTC6912-1 dual programmable-gain amplifier: word {B3..B0, A3..A0}, B3 first."""

    spec = timing.LTC6912

    def __init__(self, cs, sck, sdi, shdn):
        super().__init__(cs, sck, sdi)
        self.shdn = shdn
        self.gain_code = {"A": None, "B": None}

    def on_word(self, bits, t):
        if len(bits) != 8:
            return
        w = _bits_to_int(bits)
        self.gain_code = {"A": w & 0xF, "B": w >> 4}
        for ch, c in self.gain_code.items():
            if c not in AMP_GAINS:
                self.errors.append(f"LTC6912-1: reserved gain code {c} on channel {ch}")

    def gain(self, ch: str) -> int:
        """The programmed gain of channel A or B (0 before any write: the amplifier's reset state)."""
        if _v(self.shdn) != "0":
            return 0
        return AMP_GAINS.get(self.gain_code[ch] or 0, 0)


class Ltc2624(SpiWordSlave):
    """LTC2624 quad 12-bit DAC, 32-bit words {x8, command4, address4, data12, x4} (24-bit: no x8)."""

    spec = timing.LTC2624

    def __init__(self, cs, sck, sdi, clr, v_ref=(3.3, 3.3, 2.5, 2.5)):
        super().__init__(cs, sck, sdi)
        self.clr = Recorder(clr)
        self.v_ref = v_ref
        self.codes = [0, 0, 0, 0]
        self.writes: list[tuple[float, int, int, int]] = []   # (t_ns, command, address, code)

    def on_word(self, bits, t):
        if any(v == "0" for _, v in self.clr.wave):
            self.errors.append("LTC2624: DAC_CLR went low (clears every output)")
        if len(bits) not in (24, 32):
            return
        w = _bits_to_int(bits[-24:])
        cmd, addr, code = w >> 20, (w >> 16) & 0xF, (w >> 4) & 0xFFF
        self.writes.append((t, cmd, addr, code))
        if cmd == 0b0011:                       # write to and update DAC n
            targets = range(4) if addr == 0xF else ([addr] if addr < 4 else [])
            if not targets:
                self.errors.append(f"LTC2624: address {addr:04b} selects no DAC")
            for k in targets:
                self.codes[k] = code
        else:
            self.errors.append(f"LTC2624: command {cmd:04b} is not write-and-update (0011)")

    def voltage(self, ch: int) -> float:
        """Vout = D / 4096 * V_ref (UG230 eq. 9-1)."""
        return self.codes[ch] / 4096.0 * self.v_ref[ch]


class Ltc1407a:
    """LTC1407A-1 behind the preamp: samples V_INA/V_INB on CONV rising, shifts them out on SDO."""

    spec = timing.LTC1407A

    def __init__(self, conv, sck, sdo, amp: Ltc6912 | None, analog, *, fixed_gain: int = -1):
        """analog() -> (V_INA, V_INB) in volts at the sampling instant; gains from `amp` when given."""
        self.conv, self.sck = Recorder(conv), Recorder(sck)
        self.sdo = sdo
        self.amp, self.analog, self.fixed_gain = amp, analog, fixed_gain
        self.errors: list[str] = []
        self.samples: list[tuple[float, int, int]] = []      # (t_ns, ch0 code, ch1 code)
        self._slots: list = []
        self._n_fall = 0
        self._t_conv = None
        self._sck_rises_since_conv = 10 ** 9
        sdo.value = Logic("z")
        self._sck_h, self._sdo_h = sck._handle, sdo._handle
        self._ns_per_step = 10.0 ** (simulator.get_precision() + 9)
        cocotb.start_soon(self._conv_watch(conv))
        self._arm_sck()

    def _gain(self, ch):
        return self.amp.gain(ch) if self.amp is not None else self.fixed_gain

    async def _conv_watch(self, conv):
        while True:
            await RisingEdge(conv)
            t = now_ns()
            if self._t_conv is not None:
                await Timer(1, "ns")
                self.errors += timing.check_adc_frame(self.spec, self.conv.wave, self.sck.wave, self._t_conv, t)
            if self._sck_rises_since_conv < self.spec.min_sck_between_conv:
                continue                                   # the ADC ignores this CONV
            va, vb = self.analog()
            c0, c1 = adc_code(va, self._gain("A")), adc_code(vb, self._gain("B"))
            self.samples.append((t, c0, c1))
            self._slots = timing.adc_frame_bits(c0, c1)
            self._n_fall = 0
            self._t_conv = t
            self._sck_rises_since_conv = 0

    # SCK and SDO by bare simulator callbacks (no coroutine per edge: 10,000-conversion runs)
    def _arm_sck(self):
        simulator.register_value_change_callback(self._sck_h, self._sck_changed, simulator.VALUE_CHANGE)

    def _sck_changed(self):
        self._arm_sck()
        if self._sck_h.get_signal_val_binstr() == "1":
            self._sck_rises_since_conv += 1
            return
        if self._t_conv is None:
            return
        slot = self._slots[self._n_fall] if self._n_fall < len(self._slots) else None
        self._n_fall += 1
        simulator.register_timed_callback(self._steps(self.spec.sdo_hold), self._drive_x, slot)

    def _drive_x(self, slot):
        self._sdo_h.set_signal_val_binstr(_NO_DELAY, "x")
        simulator.register_timed_callback(self._steps(self.spec.sdo_valid - self.spec.sdo_hold), self._drive_bit,
                                          slot)

    def _drive_bit(self, slot):
        self._sdo_h.set_signal_val_binstr(_NO_DELAY, "z" if slot is None else str(slot))

    def _steps(self, ns: float) -> int:
        return round(ns / self._ns_per_step)

    def finish(self):
        """Check the last conversion's timing (call at the end of a test)."""
        if self._t_conv is not None:
            self.errors += timing.check_adc_frame(self.spec, self.conv.wave, self.sck.wave, self._t_conv, None)
            if self._sck_rises_since_conv < self.spec.frame_sck:
                self.errors.append(f"LTC1407A-1: only {self._sck_rises_since_conv} SCK cycles after the last CONV "
                                   f"(SDO left driving; UG230 asks for {self.spec.frame_sck})")
