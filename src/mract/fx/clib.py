"""The C fixed-point library (`firmware/`) on the host: its build, its tests, its ctypes binding, and
its instruction counts on a Cortex-M4 under QEMU.

`PaperAC`, `PaperCC` and `MractC` put the C chains behind the oracle's interface
(`mract.fx.oracle`), so a caller swaps one for the other; the controllers that run them in the
simulator are `mract.control.c_fixed`'s.
"""

from __future__ import annotations

import ctypes
import dataclasses
import re
import shutil
import subprocess
from pathlib import Path

from mract.errors import InputError
from mract.fx.oracle import CoilParams, FxError, FxMap, MractParams, PaperAParams, PaperCParams
from mract.fx.vectors import CHAINS, read

ROOT = Path(__file__).resolve().parents[3]
FIRMWARE = ROOT / "firmware"
BUILD = ROOT / "build" / "firmware"
ARRAY_FIELDS = {"poly_c": 5, "poly_f": 5, "arx_a": 4, "arx_b": 4}  # the fixed array sizes of mract_fx.h


# ---------------------------------------------------------------------------------------------
# host build: cmake + ctest


def _tool(name: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise InputError("host build", name, f"{name} on PATH (scripts/install-system-deps.sh installs it)")
    return path


def build_host(sanitize: bool = False, build_dir: Path | None = None) -> Path:
    """Configure and build the C library and its host tests; returns the build directory.

    sanitize=True builds with clang, AddressSanitizer and UndefinedBehaviorSanitizer.
    """
    import fcntl
    import os

    out = Path(build_dir) if build_dir is not None else BUILD / ("asan" if sanitize else "host")
    cmd = [_tool("cmake"), "-S", str(FIRMWARE), "-B", str(out), "-DCMAKE_BUILD_TYPE=Release"]
    env = None
    if sanitize:
        cmd.append("-DMRACT_FX_SANITIZE=ON")
        env = dict(os.environ, CC=shutil.which("clang") or "cc")
    out.parent.mkdir(parents=True, exist_ok=True)
    # one build at a time per directory: experiments run side by side (`mract reproduce --jobs`) share it
    with open(out.parent / f".{out.name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        _run(cmd, env=env)
        _run([_tool("cmake"), "--build", str(out), "-j", "2"])
    return out


def _run(cmd, env=None) -> str:
    res = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if res.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
    return res.stdout


def ctest(build_dir: Path) -> dict:
    """Run CTest in build_dir; returns {passed, failed, total, summary} from its summary line."""
    res = subprocess.run([_tool("ctest"), "--test-dir", str(build_dir), "--output-on-failure"],
                         capture_output=True, text=True)
    m = re.search(r"(\d+)% tests passed, (\d+) tests failed out of (\d+)", res.stdout)
    if m is None:
        raise RuntimeError(f"no CTest summary:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
    failed, total = int(m.group(2)), int(m.group(3))
    return {"passed": total - failed, "failed": failed, "total": total, "summary": m.group(0),
            "output": res.stdout}


def host_vectors(build_dir: Path | None = None, chains=None) -> dict:
    """Run the C host build over every checked-in vector file: {chain: (matched, total)}."""
    out = Path(build_dir) if build_dir is not None else build_host()
    result = {}
    for chain in chains or CHAINS:
        res = subprocess.run([str(out / "test_vectors"), chain, str(ROOT / "vectors" / f"{chain}.txt")],
                             capture_output=True, text=True)
        m = re.search(rf"vectors {re.escape(chain)}: matched (\d+) of (\d+)", res.stdout)
        result[chain] = (int(m.group(1)), int(m.group(2))) if m else (0, 0)
    return result


# ---------------------------------------------------------------------------------------------
# ctypes binding of the paper-A chain


def _struct(cls) -> type:
    fields_ = [(f.name, ctypes.c_int32 * ARRAY_FIELDS[f.name] if f.name in ARRAY_FIELDS else ctypes.c_int32)
               for f in dataclasses.fields(cls)]
    return type(cls.__name__ + "C", (ctypes.Structure,), {"_fields_": fields_})


PaperAParamsC = _struct(PaperAParams)
PaperCParamsC = _struct(PaperCParams)


class PaperAOutC(ctypes.Structure):
    _fields_ = [("t_s", ctypes.c_int32), ("t_hat", ctypes.c_int32), ("i_cmd", ctypes.c_int32)]


class PaperCOutC(ctypes.Structure):
    _fields_ = [("vel", ctypes.c_int32), ("torque", ctypes.c_int32), ("i_ref", ctypes.c_int32 * 2),
                ("duty", ctypes.c_int32 * 2), ("motor_cmd", ctypes.c_int32), ("e_k", ctypes.c_int32),
                ("over", ctypes.c_int32)]


CoilParamsC = _struct(CoilParams)


class MapC(ctypes.Structure):
    _fields_ = [("n", ctypes.c_int32), ("y", ctypes.c_int32 * 64), ("x", ctypes.c_int32 * 64),
                ("s", ctypes.c_int32 * 63), ("s_f", ctypes.c_int32 * 63)]


def _mract_struct():
    return type("MractParamsC", (ctypes.Structure,), {"_fields_": [
        (f.name, MapC if f.name in ("t_of_h", "h_up", "h_down") else ctypes.c_int32)
        for f in dataclasses.fields(MractParams)]})


MractParamsC = _mract_struct()


class ShiftC(ctypes.Structure):
    _fields_ = [("s", ctypes.c_int32), ("k", ctypes.c_int64)]


class PidC(ctypes.Structure):
    _fields_ = [(n, ctypes.c_int32) for n in ("kp", "kp_f", "ki", "ki_f", "kd", "kd_f", "ad", "i_min", "i_max", "e_frac",
                                              "w_sig", "integ", "d", "y_prev", "started")] + \
               [("sh_p", ShiftC), ("sh_i", ShiftC), ("sh_d", ShiftC)]


class MractStateC(ctypes.Structure):
    _fields_ = [("p", MractParamsC), ("pid", PidC)] + [(n, ctypes.c_int32) for n in (
        "started", "rising", "v_prev", "dv", "x_s", "v_exp", "v_exp_f", "v_meas_f", "ready")]


class MractOutC(ctypes.Structure):
    _fields_ = [("v_ref", ctypes.c_int32), ("v_s", ctypes.c_int32), ("i_ff", ctypes.c_int32), ("i_cmd", ctypes.c_int32)]


class CoilStateC(ctypes.Structure):
    _fields_ = [("p", CoilParamsC), ("ci", ctypes.c_int32), ("i_prev", ctypes.c_int32), ("ready", ctypes.c_int32)]


class PaperCStateC(ctypes.Structure):
    _fields_ = [("p", PaperCParamsC), ("q_prev", ctypes.c_int32), ("vel", ctypes.c_int32), ("integ", ctypes.c_int32),
                ("coil", CoilStateC * 2), ("started", ctypes.c_int32), ("ready", ctypes.c_int32)]


_LIB = None


def library() -> ctypes.CDLL:
    """The host shared library, (re)built once per process (an incremental build: a second of
    cmake when nothing changed), so the simulator never loads a stale build of edited sources."""
    global _LIB
    if _LIB is None:
        path = build_host() / "libmract_fx.so"
        lib = ctypes.CDLL(str(path))
        lib.mract_fx_sizeof.restype = ctypes.c_size_t
        lib.mract_fx_sizeof.argtypes = [ctypes.c_int]
        if lib.mract_fx_sizeof(0) != ctypes.sizeof(PaperAParamsC):
            raise RuntimeError("mract_fx.h and fx.oracle.PaperAParams disagree on the block layout")
        if lib.mract_fx_sizeof(2) != ctypes.sizeof(PaperCParamsC):
            raise RuntimeError("mract_fx.h and fx.oracle.PaperCParams disagree on the block layout")
        if lib.mract_fx_sizeof(6) != ctypes.sizeof(MractParamsC):
            raise RuntimeError("mract_fx.h and fx.oracle.MractParams disagree on the block layout")
        lib.mract_fx_mract_step.argtypes = [ctypes.c_void_p, ctypes.c_int32, ctypes.c_int32, ctypes.POINTER(MractOutC)]
        lib.mract_fx_mract_init.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
        lib.mract_fx_paper_a_step.argtypes = [ctypes.c_void_p, ctypes.c_int32, ctypes.c_int32,
                                              ctypes.POINTER(PaperAOutC)]
        lib.mract_fx_paper_c_step.argtypes = [ctypes.c_void_p, ctypes.c_int32, ctypes.c_int32,
                                              ctypes.POINTER(ctypes.c_int32), ctypes.c_int32,
                                              ctypes.POINTER(PaperCOutC)]
        _LIB = lib
    return _LIB


class PaperAC:
    """The C chain behind the oracle's interface: `step(hall_code, t_ref) -> (t_s, t_hat, i_cmd)`."""

    def __init__(self, p: PaperAParams):
        lib = library()
        self.lib = lib
        self.block = _block(PaperAParamsC, p)
        self.inst = (ctypes.c_int64 * ((lib.mract_fx_sizeof(1) + 7) // 8))()
        rc = lib.mract_fx_paper_a_init(self.inst, ctypes.byref(self.block))
        if rc != 0:
            raise FxError(rc, "paper-a parameter block", "rejected by mract_fx_paper_a_init")
        self.out = PaperAOutC()

    def reset(self):
        self.lib.mract_fx_paper_a_reset(self.inst)

    def step(self, hall_code: int, t_ref: int) -> tuple[int, int, int]:
        self.lib.mract_fx_paper_a_step(self.inst, hall_code, t_ref, ctypes.byref(self.out))
        o = self.out
        return o.t_s, o.t_hat, o.i_cmd


def _block(cstruct, p):
    return cstruct(**{k: (ctypes.c_int32 * len(v))(*v) if isinstance(v, list) else v for k, v in p.to_dict().items()})


class PaperCC:
    """The C paper-C chain behind the oracle's interface: `row(q, v_ref, i0, i1, motor_req)`."""

    def __init__(self, p: PaperCParams):
        lib = library()
        self.lib = lib
        if lib.mract_fx_sizeof(3) != ctypes.sizeof(PaperCStateC):
            raise RuntimeError("mract_fx.h and PaperCStateC disagree on the instance layout")
        self.block = _block(PaperCParamsC, p)
        self.inst = PaperCStateC()
        rc = lib.mract_fx_paper_c_init(ctypes.byref(self.inst), ctypes.byref(self.block))
        if rc != 0:
            raise FxError(rc, "paper-c parameter block", "rejected by mract_fx_paper_c_init")
        self.out = PaperCOutC()
        self.i_meas = (ctypes.c_int32 * 2)()

    def reset(self):
        self.lib.mract_fx_paper_c_reset(ctypes.byref(self.inst))

    def row(self, q, v_ref, i0, i1, motor_req) -> tuple[int, ...]:
        self.i_meas[0], self.i_meas[1] = i0, i1
        self.lib.mract_fx_paper_c_step(ctypes.byref(self.inst), q, v_ref, self.i_meas, motor_req, ctypes.byref(self.out))
        o, s = self.out, self.inst
        return (o.vel, o.torque, o.i_ref[0], o.i_ref[1], o.duty[0], o.duty[1], o.motor_cmd, o.e_k, o.over, s.integ,
                s.coil[0].ci, s.coil[1].ci)


def mract_block(p) -> "MractParamsC":
    """An mract parameter block as the C struct (maps padded to their fixed array sizes)."""
    vals = {}
    for f in dataclasses.fields(p):
        v = getattr(p, f.name)
        if isinstance(v, FxMap):
            vals[f.name] = MapC(v.n, (ctypes.c_int32 * 64)(*v.y), (ctypes.c_int32 * 64)(*v.x),
                                (ctypes.c_int32 * 63)(*v.s), (ctypes.c_int32 * 63)(*v.s_f))
        else:
            vals[f.name] = v
    return MractParamsC(**vals)


class MractC:
    """The C mract chain behind the oracle's interface: `row(hall_code, t_ref)`."""

    def __init__(self, p):
        lib = library()
        self.lib = lib
        self.block = mract_block(p)
        if lib.mract_fx_sizeof(7) != ctypes.sizeof(MractStateC):
            raise RuntimeError("mract_fx.h and MractStateC disagree on the instance layout")
        self.inst = MractStateC()
        rc = lib.mract_fx_mract_init(ctypes.byref(self.inst), ctypes.byref(self.block))
        if rc != 0:
            raise FxError(rc, "mract parameter block", "rejected by mract_fx_mract_init")
        self.out = MractOutC()

    def reset(self):
        self.lib.mract_fx_mract_reset(ctypes.byref(self.inst))

    def row(self, hall_code, t_ref) -> tuple[int, ...]:
        self.lib.mract_fx_mract_step(ctypes.byref(self.inst), hall_code, t_ref, ctypes.byref(self.out))
        o = self.out
        return o.v_ref, o.v_s, o.i_ff, o.i_cmd, self.inst.pid.integ, self.inst.x_s


# ---------------------------------------------------------------------------------------------
# instruction counts on a Cortex-M4 (QEMU netduinoplus2, -icount shift=0): firmware/tests/qemu

QEMU_CHAINS = {"paper-a": (0, "mract_fx_paper_a_params"), "mract": (1, "mract_fx_mract_params"),
               "paper-c": (2, "mract_fx_paper_c_params")}
ARM_FLAGS = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-O2", "-std=c99", "-Wall",
             "-Wextra", "-Werror", "-ffunction-sections", "-fdata-sections"]


def _c_init(params: dict) -> str:
    """A C designated initializer of a block from a vector case's params (maps nested by prefix)."""
    maps = {}
    items = []
    for k, v in params.items():
        for m in ("t_of_h", "h_up", "h_down"):
            if k.startswith(m + "_") and k[len(m) + 1:] in {f.name for f in dataclasses.fields(FxMap)}:
                maps.setdefault(m, []).append((k[len(m) + 1:], v))
                break
        else:
            items.append((k, v))
    val = lambda v: "{" + ", ".join(map(str, v)) + "}" if isinstance(v, list) else str(v)
    out = [f".{k} = {val(v)}" for k, v in items]
    out += [f".{m} = {{" + ", ".join(f".{k} = {val(v)}" for k, v in fs) + "}" for m, fs in maps.items()]
    return "{" + ",\n    ".join(out) + "}"


def qemu_bench(chain: str = "paper-a", case: str | None = None, timeout_s: float = 60.0) -> dict:
    """Instructions per step of `chain` on a Cortex-M4 over a vector case (default: the first,
    a closed-loop run): {"max", "mean", "overhead", "steps", "mismatches"} (the two TIM2 reads are in
    max/mean; mismatches counts steps whose outputs differ from the vectors)."""
    if chain not in QEMU_CHAINS:
        raise InputError("qemu bench chain", chain, "one of " + ", ".join(QEMU_CHAINS))
    gcc, qemu = _tool("arm-none-eabi-gcc"), _tool("qemu-system-arm")
    vf = read(ROOT / "vectors" / f"{chain}.txt")
    cs = next((c for c in vf.cases if c.name == case), None) if case else vf.cases[0]
    if cs is None or not cs.rows:
        raise InputError("qemu bench case", case, f"a case of vectors/{chain}.txt with steps")
    code, struct = QEMU_CHAINS[chain]
    out = BUILD / "qemu" / chain
    out.mkdir(parents=True, exist_ok=True)
    rows = ",\n".join("{" + ", ".join(map(str, i)) + "}" for i, _ in cs.rows)
    outs = ",\n".join("{" + ", ".join(map(str, o)) + "}" for _, o in cs.rows)
    (out / "bench_data.h").write_text(
        f"#include \"mract_fx.h\"\n#define BENCH_CHAIN {code}\n#define BENCH_N {len(cs.rows)}\n"
        f"static const {struct} bench_params = {_c_init(cs.params)};\n"
        f"static const int32_t bench_in[BENCH_N][{len(vf.inputs)}] = {{\n{rows}}};\n"
        f"static const int32_t bench_out[BENCH_N][{len(vf.outputs)}] = {{\n{outs}}};\n")
    elf = out / "bench.elf"
    srcs = [str(p) for p in sorted((FIRMWARE / "src").glob("*.c"))]
    _run([gcc, *ARM_FLAGS, "-I", str(out), "-I", str(FIRMWARE / "include"), str(FIRMWARE / "tests" / "qemu" / "bench.c"),
          *srcs, "-nostartfiles", "--specs=nano.specs", "-Wl,--gc-sections", "-T",
          str(FIRMWARE / "tests" / "qemu" / "bench.ld"), "-o", str(elf)])
    res = subprocess.run([qemu, "-M", "netduinoplus2", "-nographic", "-monitor", "none", "-serial", "none",
                          "-icount", "shift=0,sleep=off", "-semihosting-config", "enable=on,target=native",
                          "-kernel", str(elf)], capture_output=True, text=True, timeout=timeout_s)
    got = dict(re.findall(r"(overhead|max|mean|mismatches) (\d+)", res.stdout + res.stderr))  # semihosting: stderr
    if res.returncode != 0 or len(got) != 4:
        raise RuntimeError(f"qemu bench failed ({res.returncode}):\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}")
    return {"max": int(got["max"]), "mean": int(got["mean"]), "overhead": int(got["overhead"]), "steps": len(cs.rows),
            "mismatches": int(got["mismatches"])}
