"""Formal checks (mract.fpga.formal): yosys sat -prove of fx_sat / fx_rshr against the spec, and
yosys-smtbmc + z3 (k-induction and BMC) of fx_core's widths, start -> done, init keeps the done,
and proto_rx's return to idle. Each check is also run on its mutants, where it must fail."""

import pytest

from mract.fpga import formal

CHEAP = [n for n, c in formal.CHECKS.items() if c.kind == "sat" or n == "rx_returns_to_idle"]


@pytest.mark.parametrize("name", list(formal.CHECKS))
def test_property_proved(name):
    r = formal.check(name)
    assert r.proved, f"{name}: {formal.CHECKS[name].what}\n{r.log[-3000:]}"


@pytest.mark.parametrize("name, mutant", [(n, m) for n, ms in formal.MUTANTS.items() for m in ms])
def test_check_fails_on_its_mutant(name, mutant):
    r = formal.check(name, mutant)
    assert not r.proved, f"{name} still passes with mutant {mutant}"


def test_every_check_has_a_mutant_where_its_property_is_its_own():
    """Every BMC / induction property and both rshr variants and fx_sat have at least one mutant."""
    kinds = {"fx_sat", "fx_rshr_log_shifter", "fx_rshr_four_stage", "core_widths", "core_start_done",
             "core_init_keeps_done", "rx_returns_to_idle"}
    covered = {n if not n.startswith("fx_sat") else "fx_sat" for n in formal.MUTANTS}
    assert kinds <= covered
