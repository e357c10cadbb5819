"""The Spartan-3E Starter Kit top: chips' models on the SPI bus, a host on the UART (cocotb)."""

from mract.fpga import sim


def test_board_closed_loop_with_protocol_frames():
    sim.run("board_s3e", sim.MODULES["board_s3e"], "board_s3e.tb_board_s3e",
            parameters={"TICK_DIV": 4000, "TICK_W": 13, "CLKS_PER_BIT": 16})


def test_ucf_places_every_board_port_once():
    import re

    src = (sim.RTL / "board_s3e.v").read_text()
    head = src[src.index("module board_s3e"):src.index(");", src.index("module board_s3e"))]
    ports = {}
    for m in re.finditer(r"(input|output)\s+wire\s*(\[(\d+):0\])?\s*(\w+)", head):
        ports[m.group(4)] = int(m.group(3)) + 1 if m.group(3) else 1
    want = {n if w == 1 else f"{n}<{k}>" for n, w in ports.items() for k in range(w)}
    ucf = (sim.HDL / "ucf" / "board_s3e.ucf").read_text()
    locs = re.findall(r'NET\s+"([^"]+)"\s+LOC\s*=\s*"(\w+)"', ucf)
    names = [n for n, _ in locs]
    assert sorted(names) == sorted(want)
    assert len({p for _, p in locs}) == len(locs)     # no pin used twice


def _hang_probe(n, defines=None, out=None):
    import os

    env = {"MRACT_HANG_N": os.environ.get("MRACT_HANG_N", str(n))}
    if out:
        env["MRACT_HANG_OUT"] = str(out)
    sim.run("board_s3e", sim.MODULES["board_s3e"], "board_s3e.tb_board_hang",
            parameters={"TICK_DIV": 700, "TICK_W": 10, "CLKS_PER_BIT": 4}, env=env, defines=defines)


def test_board_commit_at_every_phase_of_an_update_never_hangs():
    """COMMIT at each clk of an update, then 24 at random phases: ACK, STATS, every update ends and
    equals the oracle; then SAMPLE -> OUTPUT (1,000 random phases: test_fx_chain, the cheap path)."""
    _hang_probe(24)


def test_hang_probe_fails_when_init_cuts_an_update_short():
    """Negative control: with the old core (init aborts the update) the probe sees the hang."""
    import pytest

    with pytest.raises(sim.SimulationError):
        _hang_probe(0, defines={"MRACT_MUTANT_INIT_ABORTS": 1})


def _boot(seed, defines=None):
    sim.run("board_s3e", sim.MODULES["board_s3e"], "board_s3e.tb_board_boot",
            parameters={"TICK_DIV": 700, "TICK_W": 10, "CLKS_PER_BIT": 4},
            env={"MRACT_BOOT_SEED": str(seed), "MRACT_DEFINES": ",".join(defines or {})}, defines=defines)


def test_board_boots_from_random_flip_flops_without_a_button_press():
    """Power-on reset: random register and memory contents, BTN_SOUTH low: STATS, SAMPLE -> OUTPUT."""
    for seed in (1, 2):
        _boot(seed)


def test_board_without_power_on_reset_does_not_boot_from_random_flip_flops():
    """Negative control: the button as the only reset (the old board): no clean boot STATS."""
    import pytest

    with pytest.raises(sim.SimulationError, match="AssertionError"):
        _boot(1, {"MRACT_MUTANT_NO_POR": 1})
