"""The C library's host build: CTest (API + every vector bit for bit), the same under ASan + UBSan,
and the ctypes binding the simulator loads."""

import ctypes
import dataclasses

import pytest

from mract.control import c_fixed
from mract.fx import clib
from mract.fx import oracle as fx


@pytest.fixture(scope="module")
def host():
    return clib.build_host()


def test_ctest_summary_all_passed(host):
    res = clib.ctest(host)
    assert res["failed"] == 0 and res["total"] >= 2, res["output"]
    assert "100% tests passed" in res["summary"]


def test_sanitizer_build_passes_ctest():
    out = clib.build_host(sanitize=True)
    res = clib.ctest(out)
    assert res["failed"] == 0 and res["total"] >= 2, res["output"]


def test_every_vector_matches_bit_for_bit(host):
    for chain, (matched, total) in clib.host_vectors(host).items():
        assert total > 100 and matched == total, chain


def test_ctypes_binding_matches_the_oracle_and_rejects_bad_blocks(host):
    from mract.fx.vectors import read

    closed = read(clib.ROOT / "vectors" / "paper-a.txt").cases[0]  # a converted hall-pid block
    p = dataclasses.replace(fx.PaperAParams(**closed.params), kd=5000, kd_f=20, ad=90000, i_min=-16384)
    c, py = clib.PaperAC(p), fx.PaperAFx(p)
    for k in range(300):
        ins = (300 + (k * 37) % 3000, (k * 911) % 60000 - 20000)
        assert c.step(*ins) == py.step(*ins)
    with pytest.raises(fx.FxError) as err:
        clib.PaperAC(dataclasses.replace(p, arx_nk=3))
    assert err.value.code == fx.E_ORDER
    assert ctypes.sizeof(clib.PaperAParamsC) == clib.library().mract_fx_sizeof(0)


def test_paper_c_binding_closes_the_loop_like_the_oracle(host):
    import math

    from mract import config
    from mract.control.c_fixed import PaperCController
    from mract.control.controllers import antagonistic_velocity
    from mract.control.paper_c_chain import gains_from_velocity
    from mract.sim.loop import simulate

    act = config.as_antagonistic_pair(config.load("antagonistic-joint"))
    vref = lambda t: 0.06 + 0.0 * t
    ctrl = antagonistic_velocity(rate_hz=act.control.rate_Hz, motor_rpm=50.0, reference=vref, i_max_a=0.2)
    g = gains_from_velocity(ctrl, act=act, lambda_max_j=0.01)
    logs = []
    for backend in ("c", "python"):
        pc = PaperCController(g, vref, 300 * 2 * math.pi / 60, backend=backend)
        simulate(act, 0.3, controller=pc)
        logs.append(pc.log)
    assert len(logs[0]) == 300 and logs[0] == logs[1]


def test_firmware_metrics_for_the_firmware_experiment(host):
    m = c_fixed.firmware_metrics(duration_s=1.0)
    assert m["vectors_total"] > 10000 and m["vectors_matched"] == m["vectors_total"]
    assert set(m["vectors_by_chain"]) == {"paper-a", "paper-c", "coil", "mract"}
    assert 0 < m["max_abs_diff_vs_float"] <= m["estimate_bound_Nm"] < 0.01


def test_instruction_counts_on_cortex_m4_in_qemu():
    """The chains' step functions on a Cortex-M4 (QEMU, -icount shift=0) over closed-loop vector
    cases: counts are measured, deterministic, and within the issue's targets (paper A <= 500; the
    mract chain alone well inside the 1,500 that also covers allocation and safety)."""
    import shutil

    if not (shutil.which("arm-none-eabi-gcc") and shutil.which("qemu-system-arm")):
        pytest.skip("ARM toolchain or QEMU missing (scripts/install-system-deps.sh installs them)")
    a = clib.qemu_bench("paper-a")
    assert a == clib.qemu_bench("paper-a")  # deterministic
    assert a["steps"] == 250 and 100 < a["mean"] <= a["max"] <= 500
    m = clib.qemu_bench("mract")
    assert m["max"] <= 1200
    # and the ARM build computes the vectors' outputs, bit for bit, on every step
    assert a["mismatches"] == 0 and m["mismatches"] == 0 and clib.qemu_bench("paper-c")["mismatches"] == 0
