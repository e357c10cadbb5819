"""Build the co-simulation FMU of an actuator config with pythonfmu (`mract fmu`)."""

from __future__ import annotations

import re
import shutil
import tempfile
from pathlib import Path

from mract import config as cfg
from mract.errors import InputError
from mract.fmu.slave import CONFIG_FILE

_SCRIPT = '''"""FMU entry point written by `mract fmu` for the actuator config "{name}".

The model is mract.fmu.slave.ActuatorSlave; mract must be importable by the Python that loads this
FMU{bundle_note}.
"""
import os
import sys

try:
    import mract  # noqa: F401  (an installed mract comes first)
except ImportError:
    _src = os.path.join(os.path.dirname(os.path.abspath(__file__)), "mract_src")
    if os.path.isdir(_src):
        sys.path.append(_src)

import ctypes

from mract.fmu.slave import ActuatorSlave


class {cls}(ActuatorSlave):
    pass


# pythonfmu 0.7's loader imports this module, runs this file once more with the module's namespace as
# globals (and fresh locals), takes the class from the module, then releases a reference to that
# namespace it never took (PyModule_GetDict's is borrowed). In that second run: take the reference it
# will release, and drop the module from sys.modules, so the module and its namespace are freed with
# balanced counts and the next instance in the same process imports a fresh one.
if locals() is not globals():
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))
    sys.modules.pop(__name__, None)
'''


def model_identifier(act: cfg.Actuator) -> str:
    """The FMU's model identifier (its binary's name): mract_ plus the config name as an identifier."""
    return "mract_" + re.sub(r"\W", "_", act.name).strip("_")


def build_fmu(act: cfg.Actuator, out: Path, bundle: bool = False) -> Path:
    """Write the FMU of `act` to `out` (a .fmu path). bundle: also carry mract's own source in the
    FMU's resources (used only where mract is not installed; numpy, scipy, numba ... still are needed)."""
    from pythonfmu import FmuBuilder

    if act.mechanics.mode == "prescribed":
        raise InputError("mechanics.mode", "prescribed", "free or locked (the FMU has no imposed-motion input)")
    out = Path(out)
    if out.suffix != ".fmu":
        raise InputError("--out", str(out), "a file name ending in .fmu")
    cls = model_identifier(act)
    with tempfile.TemporaryDirectory(prefix="mract_fmu_") as tmp:
        tmp = Path(tmp)
        script = tmp / f"{cls}.py"
        note = " (a copy of its source is in resources/mract_src, used when it is not installed)" if bundle else ""
        script.write_text(_SCRIPT.format(name=act.name, cls=cls, bundle_note=note))
        files = [tmp / CONFIG_FILE]
        files[0].write_text(cfg.dumps(act))
        if bundle:
            src = Path(__file__).resolve().parents[1]
            dest = tmp / "mract_src"
            shutil.copytree(src, dest / "mract", ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
            files.append(dest)
        out.parent.mkdir(parents=True, exist_ok=True)
        if out.exists():
            out.unlink()
        path = Path(FmuBuilder.build_FMU(script, dest=out, project_files=files))
    _add_initial_unknowns(path)
    return path


def _add_initial_unknowns(path: Path) -> None:
    """List the outputs under ModelStructure/InitialUnknowns, which FMI 2.0 requires for outputs whose
    initial value is calculated (pythonfmu 0.7 leaves that element out, and fmpy's validation says so)."""
    import zipfile

    with zipfile.ZipFile(path) as z:
        entries = [(info, z.read(info.filename)) for info in z.infolist()]
    rewritten = []
    for info, data in entries:
        if info.filename == "modelDescription.xml":
            text = data.decode("utf-8")
            outputs = re.search(r"<Outputs>(.*?)</Outputs>", text, re.S)
            if outputs and "<InitialUnknowns>" not in text:
                indent = re.search(r"\n([ \t]*)<Outputs>", text).group(1)
                text = text.replace("</Outputs>", "</Outputs>\n" + indent + "<InitialUnknowns>" + outputs.group(1)
                                    + "</InitialUnknowns>", 1)
            data = text.encode("utf-8")
        rewritten.append((info, data))
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for info, data in rewritten:
            z.writestr(info, data)
