"""Stage costs of `mract experiment firmware` in its quick mode (issue 22 item 4, `make demo` <= 90 s).

    PYTHONPATH=src python scripts/profile_firmware_quick.py OUT [MAX_VECTOR_STEPS]

Per stage: wall seconds, this process's CPU seconds and its waited-for children's (make/gcc, QEMU:
getrusage RUSAGE_CHILDREN), then TOTAL. MAX_VECTOR_STEPS overrides the quick mode's rows per vector
case (to compare against another cap). A development aid: it wraps the stage functions, changes nothing.
"""
from __future__ import annotations

import contextlib
import functools
import resource
import shutil
import sys
import time
from pathlib import Path

import mract.control.c_fixed as cf
import mract.device.bench as db
import mract.device.verify as dv
import mract.experiments.firmware as fw
import mract.experiments.firmware_faults as ff
import mract.fx.proofs as pf
import mract.sysid.bench as sb


def ru():
    s = resource.getrusage(resource.RUSAGE_SELF); c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.time(), s.ru_utime + s.ru_stime, c.ru_utime + c.ru_stime
tot = {}
def add(name, a, b):
    t = tot.setdefault(name, [0, 0, 0]); t[0] += b[0]-a[0]; t[1] += b[1]-a[1]; t[2] += b[2]-a[2]
def wrap(mod, attr, name):
    f = getattr(mod, attr)
    @functools.wraps(f)
    def g(*a, **k):
        x = ru(); r = f(*a, **k); add(name, x, ru()); return r
    setattr(mod, attr, g)
wrap(fw, "build_targets", "build_targets"); wrap(fw, "_make", "_make(all)"); wrap(cf, "firmware_metrics", "firmware_metrics(host vectors)")
wrap(ff, "run_all", "fault injection"); wrap(pf, "prove_all", "prove_all z3"); wrap(cf, "dv_step_max_diff", "dv_step_max_diff")
wrap(sb, "identify_bench", "identify_bench"); wrap(dv, "run_vectors", "run_vectors QEMU"); wrap(fw, "_mract_fil", "_mract_fil"); wrap(fw, "_paper_c_fil", "_paper_c_fil")
orig_open = db.open_device
@contextlib.contextmanager
def od(*a, **k):
    x = ru()
    with orig_open(*a, **k) as d: yield d
    add("open_device session(incl. inner)", x, ru())
db.open_device = od
out = Path(sys.argv[1]); shutil.rmtree(out, ignore_errors=True); out.mkdir(parents=True)
from mract.experiments.registry import REGISTRY

kw = dict(REGISTRY["firmware"].quick_kwargs); kw.update({"max_vector_steps": int(sys.argv[2])} if len(sys.argv) > 2 else {})
x = ru(); fw.run(None, out, **kw); add("TOTAL", x, ru())
for k, (w, s, c) in tot.items():
    print(f"{k:40s} wall {w:6.1f}  self-CPU {s:5.1f}  child-CPU {c:5.1f}")
w, s, c = tot["TOTAL"]
print(f"firmware quick ({kw['max_vector_steps']} rows/case): {w:.1f} s wall, {s + c:.1f} s CPU (self + children)")
