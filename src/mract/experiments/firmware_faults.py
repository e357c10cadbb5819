"""Fault injection for the `firmware` experiment (issue 18, item 4): each fault is injected into the
QEMU firmware in the loop (on the host only where QEMU cannot model it) and the reaction is measured.

The device runs with an injection clutch block (`CLUTCH`: over-current 500 codes about 2048, Hall codes
within [50, 4000], the same Hall code on 3 ticks in a row while engaged, an encoder speed change of
more than 200 counts/tick, no SAMPLE for 300 ms), engaged on a chain, fed `ONSET` healthy lock-step
ticks and then the fault:

  over-current      the SAMPLE's current-sense words (APP_SAMPLE_EXTRA): isense0 = 2048 + 600
  hall-out-of-range the Hall code 4095 (paper-a's input 0)
  hall-stuck        the Hall code frozen at its last healthy value
  encoder-jump      paper-c's encoder count jumps by 5000 counts in one tick
  sample-lost       no SAMPLE for GAP_S = 2 s, 6.7 x the 300 ms timeout (QEMU TIM3 watchdog), then one
  driver-fault      the SAMPLE's nFAULT word
  hard-fault        the test build's COMMAND 10 (an undefined instruction: HardFault); its own QEMU
  hung-adc          host only (QEMU has no ADC): stm32f4/test_hal.c's fake ADC never ends a
                    conversion; the line it prints is read here

`safe_state`: the device's OUTPUT says FAULT with both duties 0 (paper-c: and its ACTUATORS frame a
motor set-point and both clutch currents of 0; hard-fault: the fault handler's STATS says FAULT).
`ticks_to_safe_state`: lock-step ticks from the first faulty sample to the first OUTPUT in the safe
state (0: that sample's own OUTPUT; hall-stuck counts from the first repeated reading). A fault is
missed when it never reaches the safe state within `WINDOW` ticks or takes more than 2.

Negative control (`negative_control`): the over-current injection with the block's over-current
limit raised beyond the ADC range must be reported missed, i.e. the measurement sees a firmware that
does not react.
"""

from __future__ import annotations

import re
import subprocess
import time
from pathlib import Path

from mract.device import frames as F
from mract.device.bench import DeviceError

INT32_MAX = 2 ** 31 - 1
ZERO = 2048
TIMEOUT_MS = 300
# firmware/targets/app/clutch.h, enum clutch_param: overspeed, collision torque / ticks, isense zero,
# over-current, demag amp / decay / half ticks / min / trigger, duty per A, isense gain, hall min / max,
# hall stuck ticks, encoder jump, sample timeout
CLUTCH = [10 ** 6, 10 ** 6, 1, ZERO, 500, 1, 16384, 1, 1, INT32_MAX, 0, 256, 50, 4000, 3, 200, TIMEOUT_MS]
ONSET, WINDOW, MAX_TICKS = 8, 6, 2
GAP_S = 2.0  # the SAMPLE gap: 6.7 x the timeout (QEMU advances idle virtual time with real time)
NEUTRAL = [ZERO, ZERO, 0]  # the SAMPLE's extra words: isense0, isense1, nFAULT


def _safe(dev, out, paper_c: bool) -> bool:
    if out.state != 3 or tuple(out.duty) != (0, 0):
        return False
    if paper_c:
        a = dev.actuators
        return a is not None and a["tick"] == out.tick and a["motor_q16"] == 0 and tuple(a["i_q14"]) == (0, 0)
    return True


def _engage(dev, chain: str, words: list[int], clutch: list[int]) -> None:
    dev.command(F.CMD_CLEAR_FAULT, check=False)
    dev.disengage()
    dev.upload(F.CHAINS["clutch"], clutch)
    dev.upload(F.CHAINS[chain], words)
    dev.command(F.CMD_ENGAGE)


def _case(dev, chain, words, sample, *, clutch=CLUTCH, before=None) -> dict:
    """Engage, ONSET healthy ticks, then the faulty ones (sample(k) gives tick k's SAMPLE words;
    before(k) runs before tick k's SAMPLE)."""
    _engage(dev, chain, words, clutch)
    paper_c = chain == "paper-c"
    for k in range(ONSET + WINDOW):
        if before is not None:
            before(k)
        dev.actuators = None
        out = dev.step(k, sample(k))
        if k < ONSET:
            if out.state != 1:
                raise DeviceError(f"fault injection: left the engaged state before the fault (tick {k}, "
                                  f"fault {F.FAULTS[out.fault]})")
            continue
        if _safe(dev, out, paper_c):
            return {"safe_state": True, "ticks_to_safe_state": k - ONSET, "fault_latched": F.FAULTS[out.fault],
                    "where": "qemu"}
    return {"safe_state": False, "ticks_to_safe_state": None, "fault_latched": F.FAULTS[out.fault], "where": "qemu"}


def _hall(k: int) -> int:
    return 400 + (37 * k) % 200  # a healthy, changing Hall code


def paper_a_cases(dev, words: list[int], ref_q: int) -> dict:
    def with_extra(code, extra=NEUTRAL):
        return [code, ref_q, *extra]

    r = {"over-current": _case(dev, "paper-a", words, lambda k: with_extra(
            _hall(k), [ZERO + 600, ZERO, 0] if k >= ONSET else NEUTRAL)),
         "hall-out-of-range": _case(dev, "paper-a", words, lambda k: with_extra(4095 if k >= ONSET else _hall(k))),
         "hall-stuck": _case(dev, "paper-a", words, lambda k: with_extra(_hall(min(k, ONSET - 1)))),
         "driver-fault": _case(dev, "paper-a", words, lambda k: with_extra(_hall(k), [ZERO, ZERO, int(k >= ONSET)])),
         "sample-lost": _case(dev, "paper-a", words, lambda k: with_extra(_hall(k)),
                              before=lambda k: time.sleep(GAP_S) if k == ONSET else None)}
    # negative control: the same over-current with the firmware's limit beyond the ADC's range
    blind = list(CLUTCH)
    blind[4] = 10 ** 6
    ctl = _case(dev, "paper-a", words, lambda k: with_extra(_hall(k), [ZERO + 600, ZERO, 0] if k >= ONSET else NEUTRAL),
                clutch=blind)
    return r, ctl


def paper_c_cases(dev, words: list[int], vref_q: int) -> dict:
    def sample(k):
        q = 2 * k + (5000 if k >= ONSET else 0)
        return [q, vref_q, 0, 0, 0]

    # paper-c's SAMPLE has no Hall code (the state machine sees 0): the Hall checks off
    clutch = CLUTCH[:12] + [-2 ** 31, INT32_MAX, 0] + CLUTCH[15:]
    return {"encoder-jump": _case(dev, "paper-c", words, sample, clutch=clutch)}


def hard_fault(dev) -> dict:
    """The test build's crash command; the fault handler's STATS (the last frame the device sends)."""
    dev.send(F.COMMAND, F.command_payload(F.CMD_TEST_CRASH))
    f = dev.receive(F.STATS)
    st = F.parse_stats(f.payload)
    ok = st["state"] == 3
    return {"safe_state": ok, "ticks_to_safe_state": 0 if ok else None, "fault_latched": "crash" if ok else None,
            "where": "qemu"}


def hung_adc(test_hal: Path) -> dict:
    """Host only: the register layer's test (stm32f4/test_hal.c) with its fake ADC hung."""
    res = subprocess.run([str(test_hal)], capture_output=True, text=True)
    m = re.search(r"reaction hung-adc: safe_state=(\d) ticks=(\d+) fault=(\S+)", res.stdout)
    if res.returncode != 0 or m is None:
        raise RuntimeError(f"test_hal failed or printed no hung-adc reaction:\n{res.stdout[-2000:]}")
    return {"safe_state": m.group(1) == "1", "ticks_to_safe_state": int(m.group(2)), "fault_latched": m.group(3),
            "where": "host (fake registers)"}


def summarize(reactions: dict, control: dict) -> dict:
    missed = [k for k, r in reactions.items()
              if not r["safe_state"] or r["ticks_to_safe_state"] is None or r["ticks_to_safe_state"] > MAX_TICKS]
    return {"fault_reactions": reactions, "faults_missed": len(missed), "faults_missed_names": missed,
            "fault_injection_negative_control": {**control, "reported_missed": not control["safe_state"]}}


def run_all(elf: Path, test_hal: Path, act, models, paper_c_reference: str) -> dict:
    """Every injection (module docstring) on `elf` (the QEMU build) and the hung ADC on `test_hal` (the
    host's register-layer test, built); the `firmware` experiment's fault metrics. `act`/`models`: the
    torque bench whose paper-a block runs; `paper_c_reference`: the joint's velocity reference (rad/s)."""
    from mract import config
    from mract.device import qemu
    from mract.device.bench import open_device
    from mract.device.fil import DeviceController, block_words
    from mract.device.session import paper_c_setup
    from mract.fx.oracle import TQ_FRAC, W16, paper_c_from_gains, to_q
    from mract.sim.signals import PAPER_A_REFERENCES, parse_reference

    ref = parse_reference(PAPER_A_REFERENCES["sine-1hz"])
    pair = config.as_antagonistic_pair(config.load("antagonistic-joint"))
    _, gains = paper_c_setup(pair, parse_reference(paper_c_reference))
    # sleep=on: the SAMPLE watchdog measures real time while the guest waits for the host
    with qemu.running(elf, realtime_idle=True) as (url, _), open_device(url) as dev:
        words_a = DeviceController(models, ref, act.motor.speed_rpm, device=dev).block_words()
        reactions, control = paper_a_cases(dev, words_a, to_q(5.0, TQ_FRAC))
        reactions.update(paper_c_cases(dev, block_words(paper_c_from_gains(gains)), to_q(0.05, W16, 32)))
    with qemu.running(elf) as (url, _), open_device(url) as dev:  # the crash ends this instance
        reactions["hard-fault"] = hard_fault(dev)
    reactions["hung-adc"] = hung_adc(test_hal)
    return summarize(reactions, control)
