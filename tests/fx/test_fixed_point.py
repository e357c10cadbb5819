"""The fixed-point oracle (`mract.fx.oracle`): primitives, validation, full-range safety,
and closed-loop agreement with the float controller it was converted from."""

import dataclasses

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mract.errors import InputError
from mract.fx import oracle as fx


def test_rshr_rounds_half_away_from_zero():
    assert [fx.rshr(x, 1) for x in (3, -3, 1, -1, 2, -2)] == [2, -2, 1, -1, 1, -1]
    assert [fx.rshr(x, 2) for x in (5, 6, -6, 7, -5)] == [1, 2, -2, 2, -1]
    assert fx.rshr(-7, 0) == -7 and fx.rshr(3, -2) == 12 and fx.rshr(-3, -2) == -12


def test_sat_clamps_never_wraps():
    assert fx.sat(1 << 17, 18) == (1 << 17) - 1
    assert fx.sat(-(1 << 17) - 5, 18) == -(1 << 17)
    assert fx.sat(123, 18) == 123


def test_quantize_picks_the_finest_format_and_rejects_what_does_not_fit():
    m, f = fx.quantize(0.3, "kp")
    assert abs(m) <= fx.M18 and abs(m) > fx.M18 // 2 and abs(m * 2.0 ** -f - 0.3) <= 2.0 ** -(f + 1)
    with pytest.raises(InputError):
        fx.quantize(1e9, "kp")
    with pytest.raises(InputError):
        fx.quantize(float("nan"), "kp")


def base_params(**kw) -> fx.PaperAParams:
    p = fx.PaperAParams(adc_bits=12, code0=410, u_gain=70395, u_shift=11, poly_odd=0,
                        poly_c=[651, 25876, 87250, -112925, 78903], poly_f=[13, 13, 11, 11, 12],
                        arx_na=2, arx_nb=2, arx_nk=1, arx_a=[-10525, 4716, 0, 0], arx_b=[82269, 42969, 0, 0],
                        arx_f=17, y_init=325, u_init=325, kp=65620, kp_f=18, ki=103171, ki_f=20, kd=0, kd_f=30,
                        ad=65536, i_min=0, i_max=32768)
    return dataclasses.replace(p, **kw)


@pytest.mark.parametrize("change, code", [
    ({"adc_bits": 0}, fx.E_RANGE), ({"code0": 4096}, fx.E_RANGE), ({"u_shift": 41}, fx.E_FORMAT),
    ({"poly_c": [0, 0, 0, 0, -fx.M18 - 1]}, fx.E_RANGE), ({"poly_f": [31, 0, 0, 0, 0]}, fx.E_FORMAT),
    ({"arx_na": 5}, fx.E_ORDER), ({"arx_nb": 0}, fx.E_ORDER), ({"arx_nk": 3}, fx.E_ORDER),
    ({"arx_f": 25}, fx.E_FORMAT), ({"kp": -1}, fx.E_RANGE), ({"kd_f": -1}, fx.E_FORMAT),
    ({"ad": 1 << 17}, fx.E_RANGE), ({"i_min": 32768}, fx.E_LIMITS), ({"i_max": 1 << 17}, fx.E_RANGE)])
def test_bad_parameter_blocks_are_rejected_with_their_code(change, code):
    p = base_params(**change)
    assert fx.validate_paper_a(p)[0] == code
    with pytest.raises(fx.FxError) as err:
        fx.PaperAFx(p)
    assert err.value.code == code


s18 = st.integers(-fx.M18, fx.M18)


@st.composite
def paper_a_blocks(draw):
    bits = draw(st.integers(1, 16))
    na, nb = draw(st.integers(0, 4)), draw(st.integers(1, 4))
    lo = draw(st.integers(-fx.M18 - 1, fx.M18 - 1))
    frac = st.integers(0, 30)
    return fx.PaperAParams(
        adc_bits=bits, code0=draw(st.integers(0, (1 << bits) - 1)), u_gain=draw(st.integers(0, fx.M18)),
        u_shift=draw(st.integers(0, 40)), poly_odd=draw(st.integers(0, 1)),
        poly_c=draw(st.lists(s18, min_size=5, max_size=5)), poly_f=draw(st.lists(frac, min_size=5, max_size=5)),
        arx_na=na, arx_nb=nb, arx_nk=draw(st.integers(0, 2)),
        arx_a=draw(st.lists(s18, min_size=4, max_size=4)), arx_b=draw(st.lists(s18, min_size=4, max_size=4)),
        arx_f=draw(st.integers(0, 24)), y_init=draw(s18), u_init=draw(s18),
        kp=draw(st.integers(0, fx.M18)), kp_f=draw(frac), ki=draw(st.integers(0, fx.M18)), ki_f=draw(frac),
        kd=draw(st.integers(0, fx.M18)), kd_f=draw(frac), ad=draw(st.integers(0, fx.M18)),
        i_min=lo, i_max=draw(st.integers(lo + 1, fx.M18)))


@settings(max_examples=150, deadline=None)
@given(paper_a_blocks(), st.lists(st.tuples(st.integers(-(1 << 20), 1 << 20), st.integers(-(1 << 24), 1 << 24)),
                                  min_size=1, max_size=40))
def test_paper_a_full_range_never_overflows(p, inputs):
    """Any valid block, any inputs: every exact intermediate fits its declared width (the oracle
    raises OverflowError otherwise) and every stored value stays inside its own."""
    c = fx.PaperAFx(p)
    for code, r in inputs:
        ts, t_hat, i_cmd, integ, d = c.row(code, r)
        assert -(1 << 17) <= ts < (1 << 17) and -(1 << 17) <= t_hat < (1 << 17)
        assert p.i_min <= i_cmd <= p.i_max
        assert -(1 << 31) <= integ < (1 << 31) and -(1 << 31) <= d < (1 << 31)
        assert all(-(1 << 17) <= v < (1 << 17) for v in c.y + c.u)
