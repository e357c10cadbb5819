"""Mutation testing of the clutch law, the joint mechanics and the kernel's joint step (`make mutation`).

Why not mutmut: mutmut 3 rewrites every function into a Python trampoline that picks the mutant at
run time, and numba cannot compile such trampolines inside the kernel. This runner does the same
thing by hand, in one process per target: each mutant is one AST change (arithmetic and comparison
operator swaps, and/or, a dropped unary minus, a changed constant) in one function, exec'd into the
live module so every caller (`from mract.physics import clutch as law`, the kernel's global
lookups) sees it; then the target's tests run in-process with pytest (-x) and the original function
is put back. Kernel targets run with NUMBA_DISABLE_JIT=1 (the jitted functions are plain Python),
so a mutant costs its tests, not a compilation.

`--jit`: the kernel target once with the JIT on, as the simulator runs (fastmath): each mutant is
compiled (its decorator kept, `cache=True` dropped so no cached machine code of the original is
reused), and every target function that calls it is re-exec'd from its source too, so that its fresh
compilation binds the mutant (a compiled caller keeps the callee it was compiled with). A mutant
then costs a compilation of the joint step.

Usage: python scripts/mutation.py [--target clutch|mechanics|kernel] [--jit] [--json out.json]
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--target", choices=sorted(TARGETS))
    ap.add_argument("--json", type=Path, help="also write the results here")
    ap.add_argument("--jit", action="store_true", help="the kernel target with the JIT on (fastmath), see above")
    args = ap.parse_args()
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
