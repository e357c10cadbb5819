"""Paper A's fixed-point chain in Verilog, bit-exact against the integer oracle
(`mract.fx.oracle`): every row of vectors/paper-a.txt and >= 10,000 random inputs per
unit (the core's shared datapath on blocks drawn over every field's declared range, its rounding
shifter and saturation), under cocotb + Icarus."""

import pytest

from mract.fpga import sim


def test_fx_core_bit_exact_with_latency_of_its_phases():
    sim.run("fx_core", sim.MODULES["fx_core"], "fx_core.tb_fx_core")


def test_fx_core_board_build_bit_exact():
    """FIXED = 1 (constant shifts, four-stage 36-bit shifter, 38-bit datapath) at its formats."""
    sim.run("fx_core", sim.MODULES["fx_core"], "fx_core.tb_fx_core", parameters={"FIXED": 1})


def test_fx_rshr_matches_oracle_over_every_shift():
    sim.run("fx_rshr", sim.MODULES["fx_rshr"], "fx_rshr.tb_fx_rshr",
            testcase=["rshr_random", "rshr_split_modes"])


def test_fx_rshr_four_stages_as_the_board_build_uses_them():
    sim.run("fx_rshr", sim.MODULES["fx_rshr"], "fx_rshr.tb_fx_rshr",
            parameters={"W": 36, "LEFT": 0, "BIG": 10}, testcase="rshr_four_stages")


@pytest.mark.parametrize("iw, ow, n", [(56, 18, 10000), (56, 32, 2000), (56, 40, 2000), (19, 18, 2000)])
def test_fx_sat_matches_oracle(iw, ow, n):
    sim.run("fx_sat", sim.MODULES["fx_sat"], "fx_sat.tb_fx_sat", parameters={"IW": iw, "OW": ow},
            env={"MRACT_HDL_N": str(n)})


def test_ctrl_unit_synthesized_formats_bit_exact():
    sim.run("ctrl_unit", sim.MODULES["ctrl_unit"], "ctrl_unit.tb_ctrl_unit", parameters={"FIXED_FORMATS": 1},
            env={"MRACT_HDL_N": "1000"})


def test_ctrl_unit_register_bus_and_validation_with_formats_as_registers():
    sim.run("ctrl_unit", sim.MODULES["ctrl_unit"], "ctrl_unit.tb_ctrl_unit", parameters={"FIXED_FORMATS": 0},
            testcase=["golden_vectors_through_the_register_bus", "validation_codes_of_every_vector_block"])


def _init_phases(defines=None):
    sim.run("ctrl_unit", sim.MODULES["ctrl_unit"], "ctrl_unit.tb_ctrl_unit", parameters={"FIXED_FORMATS": 1},
            testcase="init_at_random_phases", defines=defines)


def test_ctrl_unit_init_at_1000_random_phases_never_loses_a_done():
    _init_phases()


def test_init_phase_probe_fails_when_init_cuts_an_update_short():
    """Negative control: the old core (init aborts the update) loses the done."""
    with pytest.raises(sim.SimulationError, match="init_at_random_phases"):
        _init_phases({"MRACT_MUTANT_INIT_ABORTS": 1})
