"""Shared machinery of the exported FMUs: variable table, modelDescription, gcc, the archive.

Follows ``fmus/build.py`` (the engine's builder): FMI headers from FMPy (``fmpy/c-code``),
``gcc -std=c99 -O2 -ffp-contract=off``, ``binaries/linux64/<id>.so`` plus ``sources/`` with
every C file listed in ``<SourceFiles>`` (so it is also a source-code FMU), fixed ZIP dates and
modes (same model, same bytes) and a GUID from the SHA-256 of the sources.  The C of an
exported FMU is the hand-written templates in ``bench/export/c`` plus one generated
``config.h`` that holds the model's numbers and its variable table.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

from ..dataset import atomic_write, check_writable
from ..errors import BenchError, FmuBuildError

__all__ = ["ExportError", "FmuVariable", "c_array", "c_string", "glue_sources", "model_identifier",
           "pack_fmu"]

C_DIR = Path(__file__).resolve().with_name("c")
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


class ExportError(BenchError, ValueError):
    """A model or option that cannot be exported (names the argument or file)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class FmuVariable:
    """One scalar variable of an exported FMU.

    Attributes
    ----------
    name : str
    value_reference : int
    type : {'Real', 'Integer', 'Boolean'}
    causality : {'input', 'output', 'parameter'}
    variability : {'continuous', 'discrete', 'fixed', 'tunable'}
    start : float
        Start value (inputs and parameters; ignored for outputs).
    description : str
    slot : int
        Index in the C data block's array of its type.
    """

    name: str
    value_reference: int
    type: str
    causality: str
    variability: str
    start: float
    description: str
    slot: int


def c_string(text: str) -> str:
    """A C string literal of ``text`` (UTF-8, escaped)."""
    out = []
    for b in text.encode("utf-8"):
        ch = chr(b)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= b < 127 and ch != "?":  # '?' avoids trigraphs
            out.append(ch)
        else:
            out.append(f"\\{b:03o}")
    return '"' + "".join(out) + '"'


def c_array(ctype: str, name: str, values, *, per_line: int = 4) -> str:
    """``static const ctype name[] = {...};`` (doubles as shortest round-trip decimals)."""
    vals = list(values)
    if ctype == "double":
        items = [repr(float(v)) for v in vals]
    else:
        items = [str(int(v)) for v in vals]
    if not items:
        items = ["0"]  # C has no empty arrays; the dimension macros keep loops from reading it
    lines = [", ".join(items[i:i + per_line]) for i in range(0, len(items), per_line)]
    return f"static const {ctype} {name}[] = {{\n    " + ",\n    ".join(lines) + "\n};\n"


def glue_sources() -> dict[str, bytes]:
    """The FMI 2.0 glue the engine and ECU FMUs use (fmus/common/fmi2_glue.c, .h): one
    implementation of every entry point and check; the exported FMUs switch on its output
    refresh through ``GLUE_REFRESH_OUTPUTS`` in their ``fmu_guid.h``."""
    import fmus

    common = Path(fmus.__file__).resolve().parent / "common"
    return {name: (common / name).read_bytes() for name in ("fmi2_glue.c", "fmi2_glue.h")}


def variables_macro(variables: list[FmuVariable]) -> str:
    """The X-macro list ``MODEL_VARIABLES(X)`` that the C templates expand into the glue table."""
    rows = [f"    X({c_string(v.name)}, {v.value_reference}, {v.type}, {v.causality}, "
            f"{v.variability}, {v.slot}, {float(v.start)!r})" for v in variables]
    return "#define MODEL_VARIABLES(X) \\\n" + " \\\n".join(rows) + "\n"


def model_identifier(path: Path) -> str:
    """A C identifier from the FMU's file name (the ``.so`` and ``modelIdentifier``)."""
    ident = re.sub(r"\W", "_", path.stem, flags=re.ASCII) or "model"
    return "_" + ident if ident[0].isdigit() else ident


def _fmi_include_dir() -> Path:
    try:
        import fmpy
    except ImportError as exc:  # pragma: no cover - fmpy is a dependency
        raise FmuBuildError(f"FMPy is needed for the FMI 2.0 headers (fmpy/c-code): {exc}") from exc
    d = Path(os.path.dirname(fmpy.__file__)) / "c-code"
    if not (d / "fmi2Functions.h").exists():
        raise FmuBuildError(f"FMI 2.0 headers not found in {d} (FMPy installation incomplete?)")
    return d


def _model_description(*, ident: str, guid: str, description: str, variables: list[FmuVariable],
                       sample_time: float, c_files: list[str], feedthrough: bool) -> str:
    w = ['<?xml version="1.0" encoding="UTF-8"?>\n',
         f'<fmiModelDescription fmiVersion="2.0" modelName="{ident}" guid="{guid}"\n'
         f'  description={quoteattr(description)}\n'
         '  author="enginebench" generationTool="enginebench export (bench/export)"\n'
         '  variableNamingConvention="flat" numberOfEventIndicators="0">\n',
         f'  <CoSimulation modelIdentifier="{ident}" needsExecutionTool="false"'
         ' canHandleVariableCommunicationStepSize="false" canInterpolateInputs="false"'
         ' maxOutputDerivativeOrder="0" canRunAsynchronuously="false"'
         ' canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false"'
         ' canGetAndSetFMUstate="false" canSerializeFMUstate="false"'
         ' providesDirectionalDerivative="false">\n',
         "    <SourceFiles>\n", *[f'      <File name="{f}"/>\n' for f in c_files],
         "    </SourceFiles>\n  </CoSimulation>\n",
         "  <LogCategories>\n"
         '    <Category name="logEvents" description="Debug messages"/>\n'
         '    <Category name="logStatusWarning" description="Warnings"/>\n'
         '    <Category name="logStatusError" description="Errors: bad arguments, bad step size, bad state"/>\n'
         '    <Category name="logAll" description="All messages"/>\n'
         "  </LogCategories>\n",
         f'  <DefaultExperiment startTime="0" stopTime="{1000 * sample_time!r}"'
         f' stepSize="{sample_time!r}"/>\n',
         "  <ModelVariables>\n"]
    outputs = []
    for idx, v in enumerate(variables, 1):
        attrs = (f"name={quoteattr(v.name)} valueReference=\"{v.value_reference}\" "
                 f"causality=\"{v.causality}\" variability=\"{v.variability}\"")
        if v.causality == "output":
            attrs += ' initial="calculated"'
            outputs.append(idx)
        elif v.causality == "parameter":
            attrs += ' initial="exact"'
        attrs += f" description={quoteattr(v.description)}"
        start = ""
        if v.causality != "output":
            if v.type == "Real":
                start = f' start="{float(v.start)!r}"'
            elif v.type == "Integer":
                start = f' start="{int(v.start)}"'
            else:
                start = f' start="{"true" if v.start else "false"}"'
        w.append(f"    <!-- {idx} -->\n    <ScalarVariable {attrs}>\n      <{v.type}{start}/>\n"
                 "    </ScalarVariable>\n")
    deps = "" if feedthrough else ' dependencies=""'
    w.append("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n")
    w.extend(f'      <Unknown index="{i}"{deps}/>\n' for i in outputs)
    w.append("    </Outputs>\n    <InitialUnknowns>\n")
    w.extend(f'      <Unknown index="{i}"{deps}/>\n' for i in outputs)
    w.append("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n")
    return "".join(w)


def _add(z: zipfile.ZipFile, arcname: str, data: bytes, *, mode: int = 0o644) -> None:
    info = zipfile.ZipInfo(arcname, date_time=_ZIP_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o100000 | mode) << 16
    info.create_system = 3
    z.writestr(info, data)


def pack_fmu(path: Path, *, ident: str, description: str, sources: dict[str, bytes],
             variables: list[FmuVariable], sample_time: float, feedthrough: bool) -> Path:
    """Compile ``sources`` with gcc and write the FMU archive at ``path`` atomically.

    Parameters
    ----------
    path : Path
        The ``.fmu`` to write (its directory must exist and be writable).
    ident : str
        ``modelIdentifier`` (C identifier).
    description : str
        The modelDescription's description.
    sources : dict of str to bytes
        File name -> content of every C file and header (``fmu_guid.h`` is added here).
    variables : list of FmuVariable
    sample_time : float
        ``DefaultExperiment stepSize`` (the only communication step the FMU accepts).
    feedthrough : bool
        Whether the outputs depend directly on the inputs (ModelStructure dependencies).

    Returns
    -------
    Path

    Raises
    ------
    FmuBuildError
        gcc missing or failing.
    OutputError
        ``path`` cannot be written (nothing is left behind).
    """
    check_writable(path, ExportError)
    gcc = shutil.which(os.environ.get("CC", "gcc"))
    if gcc is None:
        raise FmuBuildError("gcc not found on PATH (set CC to a C compiler)")
    h = hashlib.sha256(ident.encode())
    for name in sorted(sources):
        h.update(name.encode() + b"\0" + sources[name] + b"\0")
    guid = "{" + str(uuid.UUID(bytes=h.digest()[:16], version=4)) + "}"
    files = dict(sources)
    files["fmu_guid.h"] = ("/* generated by bench/export: GUID from the source hash; the outputs\n"
                           " * have direct feedthrough (fmi2_glue.c: GLUE_REFRESH_OUTPUTS) */\n"
                           f'#define MODEL_GUID "{guid}"\n'
                           "#define GLUE_REFRESH_OUTPUTS 1\n").encode()
    c_files = sorted(n for n in files if n.endswith(".c"))
    include = _fmi_include_dir()
    with tempfile.TemporaryDirectory(prefix="enginebench-export-") as tmp:
        t = Path(tmp)
        for name, data in files.items():
            (t / name).write_bytes(data)
        so = t / f"{ident}.so"
        cmd = [gcc, "-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-ffp-contract=off",
               "-Wall", "-Wextra", "-D_POSIX_C_SOURCE=200809L", f"-I{t}", f"-I{include}",
               *[str(t / c) for c in c_files], "-o", str(so), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise FmuBuildError(f"compiling the {ident} FMU failed (exit {proc.returncode}): "
                                f"{proc.stderr.strip().splitlines()[:3]}")
        xml = _model_description(ident=ident, guid=guid, description=description,
                                 variables=variables, sample_time=sample_time, c_files=c_files,
                                 feedthrough=feedthrough)
        binary = so.read_bytes()

    def write(tmp_path: str) -> None:
        with zipfile.ZipFile(tmp_path, "w") as z:
            _add(z, "modelDescription.xml", xml.encode("utf-8"))
            _add(z, f"binaries/linux64/{ident}.so", binary, mode=0o755)
            for name in sorted(files):
                _add(z, f"sources/{name}", files[name])

    return atomic_write(path, write, what="the FMU")
