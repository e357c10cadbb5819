"""Mutation testing of the clutch law, the joint mechanics and the kernel's joint step (`make mutation`).

Why not mutmut: mutmut 3 rewrites every function into a Python trampoline that picks the mutant at
run time, and numba cannot compile such trampolines inside the kernel. This runner does the same
thing by hand, in one process per target: each mutant is one AST change (arithmetic and comparison
operator swaps, and/or, a dropped unary minus, a changed constant) in one function, exec'd into the
live module so every caller (`from mract.physics import clutch as law`, the kernel's global
lookups) sees it; then the target's tests run in-process with pytest (-x) and the original function
is put back. Kernel targets run with NUMBA_DISABLE_JIT=1 (the jitted functions are plain Python),
so a mutant costs its tests, not a compilation.

The C sources (`--target c`, issue 18): every relational and logical operator of the firmware's
safety logic (the clutch state machine, the application, the STM32 register layer) and of paper C's
and the mract chain's library code is swapped (< <=, > >=, == !=, && ||), one mutant at a time, in a
copy of the tree; a mutant is killed when a test fails or hangs: the application's host test
(test_app), the register layer's (test_hal) and, for the library, CTest's golden vectors (paper-c,
mract) and API test. A mutant that does not compile is counted apart (stillborn). Equivalent
mutants are listed and justified in docs/testing.md; the kill rate is given raw and over the
non-equivalent ones. Minutes; not part of `make test`.

`--jit`: the kernel target once with the JIT on, as the simulator runs (fastmath): each mutant is
compiled (its decorator kept, `cache=True` dropped so no cached machine code of the original is
reused), and every target function that calls it is re-exec'd from its source too, so that its fresh
compilation binds the mutant (a compiled caller keeps the callee it was compiled with). A mutant
then costs a compilation of the joint step.

Usage: python scripts/mutation.py [--target clutch|mechanics|kernel|c] [--jit] [--json out.json]
Prints one line per surviving mutant and a summary; JSON last.
"""

from __future__ import annotations

import argparse
import ast
import copy
import importlib
import inspect
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGETS = {
    "clutch": ("mract.physics.clutch", None, ["tests/physics/test_fluid_clutch.py", "tests/physics/test_clutch_law.py",
                                              "tests/sim/test_kernel_vs_reference.py"]),
    "mechanics": ("mract.physics.mechanics", None, ["tests/physics/test_mechanics_values.py",
                                                    "tests/sim/test_kernel_vs_reference.py"]),
    "kernel": ("mract.sim.kernels", ["joint_step", "_slip_yield", "_advance_linear", "_crossing_time"],
               ["tests/sim/test_joint_step.py"]),
}
SWAPS = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult, ast.Pow: ast.Mult,
         ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq, ast.NotEq: ast.Eq,
         ast.And: ast.Or, ast.Or: ast.And}


def mutation_points(func: ast.FunctionDef):
    """(node path, description) of every single-change mutant of a function body (docstring excluded)."""
    points = []
    body = func.body[1:] if func.body and isinstance(func.body[0], ast.Expr) and isinstance(
        getattr(func.body[0], "value", None), ast.Constant) else func.body
    for stmt in body:
        for node in ast.walk(stmt):
            if isinstance(node, (ast.BinOp, ast.BoolOp)) and type(node.op) in SWAPS:
                points.append((node, "op", f"{type(node.op).__name__} -> {SWAPS[type(node.op)].__name__}"))
            elif isinstance(node, ast.Compare):
                for i, op in enumerate(node.ops):
                    if type(op) in SWAPS:
                        points.append((node, ("cmp", i), f"{type(op).__name__} -> {SWAPS[type(op)].__name__}"))
            elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
                points.append((node, "neg", "drop unary minus"))
            elif isinstance(node, ast.Constant) and type(node.value) in (int, float) and not isinstance(node.value, bool):
                points.append((node, "const", f"{node.value!r} -> {_new_const(node.value)!r}"))
    return points


def _new_const(v):
    if isinstance(v, int):
        return v + 1
    return v * 1.1 if v != 0.0 else 1.0


def _mutate(func: ast.FunctionDef, index: int) -> tuple[ast.FunctionDef, str, int]:
    clone = copy.deepcopy(func)
    node, kind, text = mutation_points(clone)[index]
    if kind == "op":
        node.op = SWAPS[type(node.op)]()
    elif kind == "neg":
        # replace the UnaryOp by its operand in its parent
        for parent in ast.walk(clone):
            for field, value in ast.iter_fields(parent):
                if value is node:
                    setattr(parent, field, node.operand)
                elif isinstance(value, list) and node in value:
                    value[value.index(node)] = node.operand
    elif kind == "const":
        node.value = _new_const(node.value)
    else:
        node.ops[kind[1]] = SWAPS[type(node.ops[kind[1]])]()
    return clone, text, getattr(node, "lineno", 0)


def _uncached(func: ast.FunctionDef) -> ast.FunctionDef:
    """The function with `cache=...` dropped from its decorators' keywords."""
    for dec in func.decorator_list:
        if isinstance(dec, ast.Call):
            dec.keywords = [k for k in dec.keywords if k.arg != "cache"]
    return func


def _callers(funcs, name: str) -> list:
    """The target functions whose bodies name `name` (they must be recompiled to see its mutant)."""
    return [f for f in funcs if f.name != name and any(isinstance(n, ast.Name) and n.id == name for n in ast.walk(f))]


def _exec(func: ast.FunctionDef, module) -> None:
    code = compile(ast.fix_missing_locations(ast.Module([func], type_ignores=[])), module.__file__, "exec")
    exec(code, module.__dict__)


def run_target(name: str, jit: bool = False) -> dict:
    module_name, functions, tests = TARGETS[name]
    import pytest

    module = importlib.import_module(module_name)
    tree = ast.parse(inspect.getsource(module))
    funcs = [n for n in tree.body if isinstance(n, ast.FunctionDef) and (functions is None or n.name in functions)]
    args = ["-x", "-q", "-p", "no:cacheprovider", "--no-header", "-W", "ignore"] + [str(ROOT / t) for t in tests]
    if pytest.main(args) != 0:
        raise SystemExit(f"{name}: the tests fail on the unmutated code")
    killed, survived = 0, []
    for func in funcs:
        original = module.__dict__[func.name]
        callers = _callers(funcs, func.name) if jit else []
        saved = {c.name: module.__dict__[c.name] for c in callers}
        for i in range(len(mutation_points(func))):
            mutant, text, line = _mutate(func, i)
            try:
                _exec(_uncached(mutant) if jit else mutant, module)
                for c in callers:  # recompiled from source: they bind the mutant
                    _exec(_uncached(copy.deepcopy(c)), module)
            except Exception:  # a mutant that does not even define itself counts as killed
                killed += 1
                module.__dict__[func.name] = original
                module.__dict__.update(saved)
                continue
            try:
                rc = pytest.main(args + ["--tb=no"])
            except Exception:  # a mutant that does not compile under the JIT is killed
                rc = 1
            finally:
                module.__dict__[func.name] = original
                module.__dict__.update(saved)
            if rc == 0:
                survived.append(f"{module_name}.{func.name} line {line}: {text}")
            else:
                killed += 1
    total = killed + len(survived)
    return {"target": name, "tests": tests, "mutants": total, "killed": killed, "survived": survived,
            "kill_rate": killed / total if total else None, "jit": jit}


# ---------------------------------------------------------------------------------------------
# C sources

C_SOURCES = {  # file (relative to firmware/): the tests that must catch its mutants
    "targets/app/clutch.c": ("app", "hal"),
    "targets/app/app.c": ("app", "hal"),
    "targets/stm32f4/hal_stm32f4.c": ("hal",),
    "src/mract_fx_paper_c.c": ("lib",),
    "src/mract_fx_mract.c": ("lib",),
}
# docs/testing.md, "C mutants": (file, line text stripped, mutation) judged equivalent, with the reason there
_SAT = "the value at the bound is the bound either way"
C_EQUIVALENT: dict[tuple[str, str, str], str] = {
    ("targets/app/clutch.c", "static int32_t iabs(int32_t v) { return v < 0 ? (v == INT32_MIN ? INT32_MAX : -v) : v; }",
     "< -> <="): "v = 0: -0 = 0",
    ("targets/app/clutch.c", "if (iabs(i_ctrl[k]) > c->peak) c->peak = iabs(i_ctrl[k]);", "> -> >="):
        "equal: assigns the value it already has",
    ("targets/app/clutch.c", "int64_t d = p >= 0 ? (p + (1 << 13)) >> 14 : -((-p + (1 << 13)) >> 14);", ">= -> >"):
        "p = 0 rounds to 0 on both branches",
    ("targets/app/clutch.c", "int64_t i = p >= 0 ? (p + (1 << 7)) >> 8 : -((-p + (1 << 7)) >> 8);", ">= -> >"):
        "p = 0 rounds to 0 on both branches",
    ("targets/app/clutch.c", "return (int16_t)(d > 32767 ? 32767 : d < -32767 ? -32767 : d);", "> -> >="): _SAT,
    ("targets/app/clutch.c", "return (int16_t)(d > 32767 ? 32767 : d < -32767 ? -32767 : d);", "< -> <="): _SAT,
    ("targets/app/clutch.c", "return (int32_t)(i > 131071 ? 131071 : i < -131072 ? -131072 : i);", "> -> >="): _SAT,
    ("targets/app/clutch.c", "return (int32_t)(i > 131071 ? 131071 : i < -131072 ? -131072 : i);", "< -> <="): _SAT,
    ("targets/app/clutch.c", "if (c->state != CL_DEMAG || c->fault == CF_NONE || f == CF_DRIVER) c->fault = f;",
     "|| -> &&"): "(first ||) outside demagnetizing and FAULT the latched fault is always none",
    ("targets/app/app.c", "return err ? (uint8_t)(MP_ST_PARAM_BASE + (err > 200 ? 200 : err)) : MP_ST_OK;", "> -> >="):
        _SAT,
    ("targets/app/app.c", "case MP_CMD_STREAM: telemetry_every = arg > 0 ? (uint32_t)arg : 0; return MP_ST_OK;",
     "> -> >="): "arg = 0 gives 0 both ways",
    ("targets/app/app.c", "for (int k = 0; k < n; k++) in[k] = mp_get_i32(f->payload + 4 + 4 * k);", "< -> <="):
        "in[n] (inside in[], read from inside the payload buffer) is written and never read",
    ("targets/stm32f4/hal_stm32f4.c", "volatile uint32_t *afr = pin < 8 ? &GPIO_AFRL(port) : &GPIO_AFRH(port);",
     "< -> <="): "no alternate-function pin is pin 8 (PE8 is a plain output)",
    ("targets/stm32f4/hal_stm32f4.c", "int64_t w = w_q16 > MOTOR_FULL_SCALE_Q16 ? MOTOR_FULL_SCALE_Q16 : w_q16 < "
     "-MOTOR_FULL_SCALE_Q16 ? -MOTOR_FULL_SCALE_Q16 : w_q16;", "> -> >="): _SAT,
    ("targets/stm32f4/hal_stm32f4.c", "int64_t w = w_q16 > MOTOR_FULL_SCALE_Q16 ? MOTOR_FULL_SCALE_Q16 : w_q16 < "
     "-MOTOR_FULL_SCALE_Q16 ? -MOTOR_FULL_SCALE_Q16 : w_q16;", "< -> <="): _SAT,
    ("targets/stm32f4/hal_stm32f4.c", "for (uint32_t n = 0; n < loops; n++)", "< -> <="):
        "one more poll of a bounded wait: timing only",
    ("targets/stm32f4/hal_stm32f4.c", "int32_t m = d < 0 ? -(int32_t)d : d;", "< -> <="): "d = 0: -0 = 0",
    ("targets/stm32f4/hal_stm32f4.c", "GPIO_BSRR(GPIOE) = d0 < 0 ? (1u << 8) : (1u << (8 + 16));", "< -> <="):
        "at zero duty EN is low and the DRV8874 brakes low-side whatever PH is",
    ("targets/stm32f4/hal_stm32f4.c", "GPIO_BSRR(GPIOE) = d1 < 0 ? (1u << 10) : (1u << (10 + 16));", "< -> <="):
        "at zero duty EN is low and the DRV8874 brakes low-side whatever PH is",
    ("src/mract_fx_paper_c.c", "mag = fx_sat32(torque < 0 ? -(int64_t)torque : torque);", "< -> <="): "-0 = 0",
    ("src/mract_fx_paper_c.c", "extra = mag <= p->deadband ? 0", "<= -> <"): "at mag = deadband the extra is k 0 = 0",
    ("src/mract_fx_paper_c.c", "if (drive > p->i_max) drive = p->i_max;", "> -> >="): _SAT,
    ("src/mract_fx_paper_c.c", "out->i_ref[0] = torque >= 0 ? drive : p->bias;", ">= -> >"):
        "torque = 0: drive = min(bias + 0, i_max) = bias, so both clutches get bias either way",
    ("src/mract_fx_paper_c.c", "out->i_ref[1] = torque >= 0 ? p->bias : drive;", ">= -> >"):
        "torque = 0: drive = bias (see i_ref[0])",
    ("src/mract_fx_mract.c", "code = hall_code < 0 ? 0 : (hall_code > top ? top : hall_code);", "< -> <="): _SAT,
    ("src/mract_fx_mract.c", "code = hall_code < 0 ? 0 : (hall_code > top ? top : hall_code);", "> -> >="): _SAT,
    ("src/mract_fx_mract.c", "r = t_ref < p->t_lo ? p->t_lo : (t_ref > p->t_hi ? p->t_hi : t_ref); /* 1 */", "< -> <="):
        _SAT,
    ("src/mract_fx_mract.c", "r = t_ref < p->t_lo ? p->t_lo : (t_ref > p->t_hi ? p->t_hi : t_ref); /* 1 */", "> -> >="):
        _SAT,
    ("src/mract_fx_mract.c", "i_ff = i_ff < -p->i_max ? -p->i_max : (i_ff > p->i_max ? p->i_max : i_ff);", "< -> <="):
        _SAT,
    ("src/mract_fx_mract.c", "i_ff = i_ff < -p->i_max ? -p->i_max : (i_ff > p->i_max ? p->i_max : i_ff);", "> -> >="):
        _SAT,
}
_C_OPS = [(r"(?<![<>=!])<=(?!=)", "<="), (r">=", ">="), (r"==", "=="), (r"!=", "!="), (r"&&", "&&"), (r"\|\|", "||"),
          (r"(?<![<\-])<(?![<=])", "<"), (r"(?<![>\-])>(?![>=])", ">")]
_C_SWAP = {"<=": "<", "<": "<=", ">=": ">", ">": ">=", "==": "!=", "!=": "==", "&&": "||", "||": "&&"}


def _code_spans(line: str, in_comment: bool):
    """The parts of a C line outside comments and string literals: [(start, end)], still-in-comment."""
    spans, i, start = [], 0, 0
    while i < len(line):
        if in_comment:
            j = line.find("*/", i)
            if j < 0:
                return spans, True
            i = start = j + 2
            in_comment = False
        elif line.startswith("/*", i):
            spans.append((start, i))
            in_comment = True
            i += 2
        elif line.startswith("//", i):
            spans.append((start, i))
            return spans, False
        elif line[i] == '"':
            spans.append((start, i))
            j = line.find('"', i + 1)
            i = start = (j + 1) if j >= 0 else len(line)
        else:
            i += 1
    spans.append((start, len(line)))
    return spans, in_comment


def c_mutants(text: str):
    """(line index, column, operator, replacement) of every operator swap outside comments, strings
    and preprocessor lines."""
    import re

    out, in_comment = [], False
    for n, line in enumerate(text.splitlines()):
        if line.lstrip().startswith("#"):
            continue
        spans, in_comment_after = _code_spans(line, in_comment)
        in_comment = in_comment_after
        for a, b in spans:
            seg = line[a:b]
            taken = set()
            for pat, op in _C_OPS:
                for m in re.finditer(pat, seg):
                    if m.start() in taken:
                        continue
                    taken.update(range(m.start(), m.end()))
                    out.append((n, a + m.start(), op, _C_SWAP[op]))
    return sorted(out)


# the application's tests run under ASan + UBSan as in `make test` (an out-of-bounds loop bound is caught)
SAN = ["-fsanitize=address,undefined", "-fno-sanitize-recover=all"]


def _c_configs(tree: Path) -> dict:
    """Per test: (compiler flags, its sources, the commands that run it)."""
    fw = tree / "firmware"
    tg = fw / "targets"
    inc = [f"-I{tg / 'app'}", f"-I{fw / 'protocol'}", f"-I{fw / 'include'}", f"-I{tg / 'stm32f4'}"]
    lib = sorted(fw / "src" / p.name for p in (ROOT / "firmware" / "src").glob("*.c"))
    app = [tg / "app" / "app.c", tg / "app" / "clutch.c", fw / "protocol" / "mract_proto.c"]
    t = fw / "tests"
    return {
        "app": (inc + SAN + ["-DAPP_LOCKSTEP=1", "-DAPP_RACE_HOOK=1"], [tg / "test_app.c", *app], [[]]),
        "hal": (inc + SAN + ["-DMRACT_FAKE_REGS=1"], [tg / "stm32f4" / "test_hal.c", tg / "stm32f4" / "hal_stm32f4.c",
                                                tg / "app" / "chain.c", *app, *lib], [[]]),
        "lib": ([f"-I{fw / 'include'}"], [t / "test_vectors.c", t / "vectors.c", t / "chains.c", *lib],
                [["paper-c", str(tree / "vectors" / "paper-c.txt")], ["mract", str(tree / "vectors" / "mract.txt")]]),
        "api": ([f"-I{fw / 'include'}"], [t / "test_api.c", *lib], [[]]),
    }


def _c_tests(tree: Path, which: tuple[str, ...], build: Path, changed: Path | None = None) -> bool:
    """True when every test of `which` passes on the tree (a compile error raises CalledProcessError).
    Objects are cached per test; only `changed` (the mutated file) is recompiled."""
    configs = _c_configs(tree)
    which = tuple(which) + (("api",) if "lib" in which else ())
    for name in which:
        flags, sources, runs = configs[name]
        objs = []
        for src in sources:
            obj = build / name / (src.stem + ".o")
            obj.parent.mkdir(parents=True, exist_ok=True)
            if not obj.exists() or src == changed:
                subprocess.run(["cc", "-std=gnu99", "-O1", "-w", *flags, "-c", str(src), "-o", str(obj)], check=True,
                               capture_output=True)
            objs.append(str(obj))
        exe = build / name / "test"
        subprocess.run(["cc", *objs, *(SAN if SAN[0] in flags else []), "-o", str(exe)], check=True,
                       capture_output=True)
        for args in runs:
            try:
                if subprocess.run([str(exe), *args], capture_output=True, timeout=20).returncode != 0:
                    return False
            except subprocess.TimeoutExpired:
                return False
    return True


def run_c() -> dict:
    import shutil
    import tempfile

    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        tree, build = Path(tmp) / "tree", Path(tmp) / "build"
        build.mkdir()
        shutil.copytree(ROOT / "firmware", tree / "firmware")
        shutil.copytree(ROOT / "vectors", tree / "vectors")
        results = []
        for rel, which in C_SOURCES.items():
            path = tree / "firmware" / rel
            original = path.read_text()
            if not _c_tests(tree, which, build):
                raise SystemExit(f"c: the tests fail on the unmutated {rel}")
            lines = original.splitlines(keepends=True)
            killed, survived, stillborn, equivalent = 0, [], 0, []
            for n, col, op, new in c_mutants(original):
                mutated = lines[:n] + [lines[n][:col] + new + lines[n][col + len(op):]] + lines[n + 1:]
                path.write_text("".join(mutated))
                key = (rel, lines[n].strip(), f"{op} -> {new}")
                try:
                    ok = _c_tests(tree, which, build, changed=path)
                except subprocess.CalledProcessError:
                    stillborn += 1
                    continue
                finally:
                    path.write_text(original)
                    for w in which:  # the mutated object must not stay in the cache
                        (build / w / (path.stem + ".o")).unlink(missing_ok=True)
                    if "lib" in which:
                        (build / "api" / (path.stem + ".o")).unlink(missing_ok=True)
                if not ok:
                    killed += 1
                elif key in C_EQUIVALENT:
                    equivalent.append(f"{rel}:{n + 1}: {op} -> {new}  ({C_EQUIVALENT[key]})")
                else:
                    survived.append(f"{rel}:{n + 1}: {op} -> {new}  in: {lines[n].strip()}")
                    print("  survived: " + survived[-1], flush=True)
            results.append({"file": rel, "tests": list(which), "killed": killed, "survived": survived,
                            "equivalent": equivalent, "stillborn": stillborn})
            print(f"{rel}: {killed} killed, {len(survived)} survived, {len(equivalent)} equivalent, "
                  f"{stillborn} stillborn", flush=True)
    killed = sum(r["killed"] for r in results)
    surv = sum(len(r["survived"]) for r in results)
    eq = sum(len(r["equivalent"]) for r in results)
    total = killed + surv + eq
    return {"target": "c", "mutants": total, "killed": killed, "equivalent": eq, "survived_count": surv,
            "survived": [s for r in results for s in r["survived"]],
            "kill_rate": killed / total if total else None,
            "kill_rate_non_equivalent": killed / (killed + surv) if killed + surv else None,
            "files": results, "wall_s": time.perf_counter() - start}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", choices=sorted(TARGETS) + ["c"])
    ap.add_argument("--json", type=Path, help="also write the results here")
    ap.add_argument("--jit", action="store_true", help="the kernel target with the JIT on (fastmath), see above")
    args = ap.parse_args()
    if args.target == "c":
        result = run_c()
        for line in result["survived"]:
            print("  survived: " + line)
        print(f"c: {result['killed']}/{result['mutants']} killed (raw {100 * result['kill_rate']:.1f} %, "
              f"non-equivalent {100 * result['kill_rate_non_equivalent']:.1f} %)")
        if args.json:
            args.json.write_text(json.dumps(result, indent=1))
        print("RESULT " + json.dumps(result))
        return
    if args.target:  # one target in this process
        if args.target == "kernel" and not args.jit:
            # mutants of jitted functions reach their callers only with the JIT off (or recompiled:
            # --jit); numba reads this at import, which run_target does after this line
            os.environ["NUMBA_DISABLE_JIT"] = "1"
        result = run_target(args.target, jit=args.jit and args.target == "kernel")
        print("RESULT " + json.dumps(result))
        return
    results, start = [], time.perf_counter()
    for name in (["kernel"] if args.jit else TARGETS):
        env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
        if name == "kernel" and not args.jit:
            env["NUMBA_DISABLE_JIT"] = "1"
        else:
            env.pop("NUMBA_DISABLE_JIT", None)
        proc = subprocess.run([sys.executable, __file__, "--target", name] + (["--jit"] if args.jit else []), env=env,
                              cwd=ROOT, capture_output=True, text=True)
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
        if proc.returncode != 0 or not lines:
            raise SystemExit(f"{name}: mutation run failed\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
        results.append(json.loads(lines[-1][len("RESULT "):]))
    for r in results:
        print(f"{r['target']}: {r['killed']}/{r['mutants']} killed ({100 * r['kill_rate']:.1f} %)")
        for s in r["survived"]:
            print("  survived: " + s)
    killed = sum(r["killed"] for r in results)
    total = sum(r["mutants"] for r in results)
    summary = {"mutants": total, "killed": killed, "kill_rate": killed / total, "wall_s": time.perf_counter() - start,
               "targets": results}
    if args.json:
        args.json.write_text(json.dumps(summary, indent=1))
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
