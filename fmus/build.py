"""Build the engine and ecu FMUs (FMI 2.0 co-simulation) from the C sources in ``fmus/``.

The build needs only gcc and the FMI headers shipped with FMPy (``fmpy/c-code``); it never
touches the network. Each FMU is described once, in ``fmus/<name>/variables.h`` (an X-macro
list that the C code includes): this module parses it to write ``modelDescription.xml``, so the
XML and the C variable table cannot drift apart.

The ``.fmu`` archive holds ``modelDescription.xml``, ``binaries/linux64/<name>.so`` and
``sources/`` (all C files plus the generated ``fmu_guid.h``), and lists the C files in
``<SourceFiles>`` so it is also a source-code FMU. The GUID is derived from the SHA-256 of the
sources and of this file.
The archive is reproducible: its entries carry a fixed date and fixed modes, so rebuilding
the same sources gives the same bytes (the FMU SHA-256 that datasets record).

Command line::

    python -m fmus.build [engine|ecu|all] [--force]
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import fcntl
import hashlib
import io
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from typing import Iterator, Sequence
from xml.sax.saxutils import escape, quoteattr

__all__ = ["FmuBuildError", "FMU_NAMES", "ensure_fmu", "fmu_output_dir", "sha256_of", "parse_variables",
           "model_description_xml", "Variable", "main"]

FMU_NAMES: tuple[str, ...] = ("engine", "ecu")
_HERE = pathlib.Path(__file__).resolve().parent
_SOURCE_SUFFIXES = (".c", ".h")
_DESCRIPTIONS = {
    "engine": "Mean-value model of a 5.3 L V8 (GM LM7) on a speed-controlled dyno: throttle, manifold, "
              "speed-density air, injector dead time, X-tau wall wetting, torque, exhaust transport "
              "delay, UEGO, sensor noise and faults (fmus/MODEL.md section 1).",
    "ecu": "Production-style closed-loop fuel and spark controller: MAF feed-forward, wall-wetting "
           "compensation, STFT PI, LTFT block learn, dead-time table, base spark map (fmus/MODEL.md section 2).",
}

# name -> (BaseUnit attributes); factor/offset convert to SI: value_SI = factor * value + offset
_UNITS: dict[str, dict[str, str]] = {
    "1": {},
    "%": {"factor": "0.01"},
    "ms": {"s": "1", "factor": "0.001"},
    "s": {"s": "1"},
    "deg": {"rad": "1", "factor": "0.017453292519943295"},
    "V": {"kg": "1", "m": "2", "s": "-3", "A": "-1"},
    "rpm": {"rad": "1", "s": "-1", "factor": "0.10471975511965977"},
    "kPa": {"kg": "1", "m": "-1", "s": "-2", "factor": "1000"},
    "degC": {"K": "1", "offset": "273.15"},
    "K": {"K": "1"},
    "N.m": {"kg": "1", "m": "2", "s": "-2"},
    "g/s": {"kg": "1", "s": "-1", "factor": "0.001"},
    "g": {"kg": "1", "factor": "0.001"},
    "mg": {"kg": "1", "factor": "1e-06"},
    "mm2": {"m": "2", "factor": "1e-06"},
}


class FmuBuildError(RuntimeError):
    """An FMU could not be compiled or packed (compiler missing, compile error, bad source)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class Variable:
    """One entry of a ``variables.h`` file.

    Attributes
    ----------
    type : {'Real', 'Integer', 'Boolean'}
    name : str
    value_reference : int
    causality : {'input', 'parameter', 'output'}
    variability : {'continuous', 'discrete', 'fixed', 'tunable'}
    initial : {'exact', 'calculated', 'approx'}
    start : str
        Start value as written in the file (ignored for calculated outputs).
    unit : str
        Unit name ('' for Integer/Boolean).
    description : str
    """

    type: str
    name: str
    value_reference: int
    causality: str
    variability: str
    initial: str
    start: str
    unit: str
    description: str


def sha256_of(path: str | os.PathLike[str]) -> str:
    """Return the hexadecimal SHA-256 digest of a file.

    Parameters
    ----------
    path : path-like
        File to hash.

    Returns
    -------
    str
        64 lowercase hex digits.
    """
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 16), b""):
            h.update(block)
    return h.hexdigest()


def parse_variables(path: str | os.PathLike[str]) -> list[Variable]:
    """Parse a ``variables.h`` X-macro file.

    Parameters
    ----------
    path : path-like
        The file; every line starting with ``VAR(`` is one variable with nine comma-separated
        fields: type, name, value reference, causality, variability, initial, start, unit (quoted),
        description (quoted).

    Returns
    -------
    list of Variable
        In file order (the order of ``<ModelVariables>``).

    Raises
    ------
    FmuBuildError
        On a malformed line, duplicate name or duplicate value reference.
    """
    out: list[Variable] = []
    names: set[str] = set()
    vrs: set[int] = set()
    text = pathlib.Path(path).read_text(encoding="utf-8")
    for lineno, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s.startswith("VAR("):
            continue
        if not s.endswith(")"):
            raise FmuBuildError(f"{path}:{lineno}: VAR line must end with ')'; got {s!r}")
        fields = next(csv.reader([s[4:-1]], skipinitialspace=True, quotechar='"'))
        if len(fields) != 9:
            raise FmuBuildError(f"{path}:{lineno}: expected 9 fields; got {len(fields)}")
        fields = [f.strip() for f in fields]
        try:
            vr = int(fields[2])
        except ValueError:
            raise FmuBuildError(f"{path}:{lineno}: value reference must be an integer; got {fields[2]!r}") from None
        v = Variable(type=fields[0], name=fields[1], value_reference=vr, causality=fields[3],
                     variability=fields[4], initial=fields[5], start=fields[6], unit=fields[7],
                     description=fields[8])
        if v.type not in ("Real", "Integer", "Boolean"):
            raise FmuBuildError(f"{path}:{lineno}: unsupported type {v.type!r}")
        if v.name in names or vr in vrs:
            raise FmuBuildError(f"{path}:{lineno}: duplicate name or value reference ({v.name}, {vr})")
        if v.type == "Real" and v.unit not in _UNITS:
            raise FmuBuildError(f"{path}:{lineno}: unit {v.unit!r} has no UnitDefinition in fmus/build.py")
        names.add(v.name)
        vrs.add(vr)
        out.append(v)
    if not out:
        raise FmuBuildError(f"{path}: no VAR(...) lines")
    return out


def _source_files(name: str) -> list[pathlib.Path]:
    """C sources of one FMU: its own folder plus ``fmus/common``, sorted by file name."""
    files = []
    for folder in (_HERE / "common", _HERE / name):
        files.extend(p for p in folder.iterdir() if p.is_file() and p.suffix in _SOURCE_SUFFIXES)
    basenames = [p.name for p in files]
    if len(set(basenames)) != len(basenames):
        raise FmuBuildError(f"{name}: source file names collide between common/ and {name}/: {sorted(basenames)}")
    return sorted(files, key=lambda p: p.name)


def _guid(name: str, sources: Sequence[pathlib.Path]) -> str:
    h = hashlib.sha256()
    h.update(name.encode())
    for p in [*sources, pathlib.Path(__file__).resolve()]:
        h.update(p.name.encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return "{" + str(uuid.UUID(bytes=h.digest()[:16], version=4)) + "}"


def _format_start(v: Variable) -> str:
    if v.type == "Boolean":
        return "true" if v.start not in ("0", "false") else "false"
    if v.type == "Integer":
        return str(int(v.start))
    return repr(float(v.start))


def model_description_xml(name: str, variables: Sequence[Variable], guid: str,
                          source_files: Sequence[str]) -> str:
    """Render ``modelDescription.xml`` for one FMU.

    Parameters
    ----------
    name : str
        Model identifier (``engine`` or ``ecu``).
    variables : sequence of Variable
        From :func:`parse_variables`.
    guid : str
        The GUID compiled into the binary.
    source_files : sequence of str
        C files (relative to ``sources/``) for ``<SourceFiles>``.

    Returns
    -------
    str
        The XML document.
    """
    w = io.StringIO()
    w.write('<?xml version="1.0" encoding="UTF-8"?>\n')
    w.write(f'<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{guid}"\n'
            f'  description={quoteattr(_DESCRIPTIONS[name])}\n'
            '  author="enginebench" generationTool="enginebench fmus/build.py"\n'
            '  variableNamingConvention="flat" numberOfEventIndicators="0">\n')
    w.write(f'  <CoSimulation modelIdentifier="{name}" needsExecutionTool="false"'
            ' canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false"'
            ' maxOutputDerivativeOrder="0" canRunAsynchronuously="false"'
            ' canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="false"'
            ' canGetAndSetFMUstate="false" canSerializeFMUstate="false"'
            ' providesDirectionalDerivative="false">\n')
    w.write("    <SourceFiles>\n")
    for f in source_files:
        w.write(f'      <File name="{f}"/>\n')
    w.write("    </SourceFiles>\n  </CoSimulation>\n")
    used = sorted({v.unit for v in variables if v.type == "Real"})
    w.write("  <UnitDefinitions>\n")
    for u in used:
        base = _UNITS[u]
        attrs = " ".join(f'{k}="{val}"' for k, val in base.items())
        w.write(f'    <Unit name={quoteattr(u)}><BaseUnit {attrs}/></Unit>\n' if attrs
                else f'    <Unit name={quoteattr(u)}/>\n')
    w.write("  </UnitDefinitions>\n")
    w.write("  <LogCategories>\n"
            '    <Category name="logEvents" description="Debug messages"/>\n'
            '    <Category name="logStatusWarning" description="Warnings"/>\n'
            '    <Category name="logStatusError" description="Errors: bad arguments, bad step size, bad state"/>\n'
            '    <Category name="logAll" description="All messages"/>\n'
            "  </LogCategories>\n")
    step = "0.01"
    w.write(f'  <DefaultExperiment startTime="0" stopTime="10" stepSize="{step}"/>\n')
    w.write("  <ModelVariables>\n")
    outputs: list[int] = []
    for idx, v in enumerate(variables, 1):
        attrs = (f'name="{v.name}" valueReference="{v.value_reference}" causality="{v.causality}"'
                 f' variability="{v.variability}"')
        if v.causality == "output":
            attrs += f' initial="{v.initial}"'
            outputs.append(idx)
        elif v.causality == "parameter":
            attrs += ' initial="exact"'
        attrs += f" description={quoteattr(v.description)}"
        typed = ""
        if v.type == "Real":
            typed += f' unit="{escape(v.unit)}"'
        if v.causality != "output":
            typed += f' start="{_format_start(v)}"'
        w.write(f"    <!-- {idx} -->\n    <ScalarVariable {attrs}>\n      <{v.type}{typed}/>\n"
                "    </ScalarVariable>\n")
    w.write("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n")
    for i in outputs:
        w.write(f'      <Unknown index="{i}"/>\n')
    w.write("    </Outputs>\n    <InitialUnknowns>\n")
    for i in outputs:
        w.write(f'      <Unknown index="{i}"/>\n')
    w.write("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n")
    return w.getvalue()


def fmu_output_dir() -> pathlib.Path:
    """Directory that holds the built ``.fmu`` files.

    Returns
    -------
    pathlib.Path
        ``$ENGINEBENCH_FMU_DIR`` if set; else ``fmus/build/`` beside the sources when it can be
        created and written; else ``~/.cache/enginebench/fmus``. The directory exists on return.

    Raises
    ------
    FmuBuildError
        If ``ENGINEBENCH_FMU_DIR`` is set but cannot be created or written.
    """
    env = os.environ.get("ENGINEBENCH_FMU_DIR")
    if env:
        d = pathlib.Path(env).expanduser()
        try:
            d.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise FmuBuildError(f"ENGINEBENCH_FMU_DIR={env!r} cannot be created: {e}") from e
        if not os.access(d, os.W_OK):
            raise FmuBuildError(f"ENGINEBENCH_FMU_DIR={env!r} is not writable")
        return d
    local = _HERE / "build"
    try:
        local.mkdir(exist_ok=True)
        if os.access(local, os.W_OK):
            return local
    except OSError:
        pass
    d = pathlib.Path.home() / ".cache" / "enginebench" / "fmus"
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise FmuBuildError(f"no writable FMU output directory ({local} and {d}): {e}") from e
    return d


@contextlib.contextmanager
def _locked(path: pathlib.Path) -> Iterator[None]:
    with open(path, "a+") as f:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f.fileno(), fcntl.LOCK_UN)


def _fmu_guid(fmu: pathlib.Path) -> str | None:
    """GUID recorded in an existing .fmu, or None if it cannot be read."""
    try:
        with zipfile.ZipFile(fmu) as z:
            xml = z.read("modelDescription.xml").decode("utf-8")
    except (OSError, KeyError, zipfile.BadZipFile):
        return None
    m = re.search(r'guid="([^"]+)"', xml)
    return m.group(1) if m else None


def _is_stale(fmu: pathlib.Path, sources: Sequence[pathlib.Path], guid: str) -> bool:
    if not fmu.exists():
        return True
    mtime = fmu.stat().st_mtime
    if any(p.stat().st_mtime > mtime for p in [*sources, pathlib.Path(__file__).resolve()]):
        return True
    return _fmu_guid(fmu) != guid


def _fmi_include_dir() -> pathlib.Path:
    try:
        import fmpy
    except ImportError as e:
        raise FmuBuildError(f"FMPy is needed for the FMI 2.0 headers (fmpy/c-code): {e}") from e
    d = pathlib.Path(os.path.dirname(fmpy.__file__)) / "c-code"
    if not (d / "fmi2Functions.h").exists():
        raise FmuBuildError(f"FMI 2.0 headers not found in {d} (FMPy installation incomplete?)")
    return d


# Fixed entry date (the ZIP epoch) and modes: the archive depends only on its contents, so a
# rebuild of the same sources has the same SHA-256 (datasets record it as provenance).
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def _add(z: zipfile.ZipFile, arcname: str, data: bytes, *, mode: int = 0o644) -> None:
    info = zipfile.ZipInfo(arcname, date_time=_ZIP_DATE)
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o100000 | mode) << 16  # regular file
    info.create_system = 3  # Unix, whatever the host
    z.writestr(info, data)


def _file_mode() -> int:
    """0666 minus the umask: the mode ``open`` would give a new file."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def _build(name: str, out: pathlib.Path, sources: Sequence[pathlib.Path], guid: str) -> None:
    gcc = shutil.which(os.environ.get("CC", "gcc"))
    if gcc is None:
        raise FmuBuildError("gcc not found on PATH (set CC to a C compiler)")
    include = _fmi_include_dir()
    variables = parse_variables(_HERE / name / "variables.h")
    c_files = [p for p in sources if p.suffix == ".c"]
    with tempfile.TemporaryDirectory(prefix=f"enginebench-{name}-") as tmp:
        t = pathlib.Path(tmp)
        guid_h = t / "fmu_guid.h"
        guid_h.write_text("/* generated by fmus/build.py: GUID derived from the source hash */\n"
                          f'#define MODEL_GUID "{guid}"\n', encoding="utf-8")
        so = t / f"{name}.so"
        cmd = [gcc, "-std=c99", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-ffp-contract=off",
               "-Wall", "-Wextra", "-D_POSIX_C_SOURCE=200809L",
               f"-I{t}", f"-I{_HERE / 'common'}", f"-I{_HERE / name}", f"-I{include}",
               *map(str, c_files), "-o", str(so), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise FmuBuildError(f"compiling the {name} FMU failed (exit {proc.returncode}):\n"
                                f"{' '.join(cmd)}\n{proc.stderr}")
        xml = model_description_xml(name, variables, guid, [p.name for p in c_files])
        fd, tmpzip = tempfile.mkstemp(prefix=f".{name}-", suffix=".fmu.tmp", dir=out)
        os.close(fd)
        try:
            with zipfile.ZipFile(tmpzip, "w") as z:
                _add(z, "modelDescription.xml", xml.encode("utf-8"))
                _add(z, f"binaries/linux64/{name}.so", so.read_bytes(), mode=0o755)
                for p in sources:
                    _add(z, f"sources/{p.name}", p.read_bytes())
                _add(z, "sources/fmu_guid.h", guid_h.read_bytes())
            os.chmod(tmpzip, _file_mode())  # mkstemp makes 0600; give what open() would
            os.replace(tmpzip, out / f"{name}.fmu")
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmpzip)
            raise


def ensure_fmu(name: str, *, force: bool = False) -> pathlib.Path:
    """Return the path of an up-to-date ``.fmu``, building it when needed.

    Parameters
    ----------
    name : {'engine', 'ecu'}
        Which FMU.
    force : bool, optional
        Rebuild even if the existing file is current.

    Returns
    -------
    pathlib.Path
        ``<output dir>/<name>.fmu`` (see :func:`fmu_output_dir`).

    Raises
    ------
    ValueError
        If ``name`` is not one of :data:`FMU_NAMES`.
    FmuBuildError
        If compiling or packing fails.

    Notes
    -----
    The FMU is rebuilt when it is missing, older than any of its sources (``fmus/common``,
    ``fmus/<name>``, this file), or its GUID differs from the hash of the current sources.
    Concurrent callers are serialised with an ``fcntl`` lock on ``<output dir>/.<name>.lock``;
    the archive is written to a temporary file and moved into place with ``os.replace``.
    """
    if name not in FMU_NAMES:
        raise ValueError(f"name must be one of {FMU_NAMES}; got {name!r}")
    sources = _source_files(name)
    guid = _guid(name, sources)
    out = fmu_output_dir()
    fmu = out / f"{name}.fmu"
    if not force and not _is_stale(fmu, sources, guid):
        return fmu
    try:
        with _locked(out / f".{name}.lock"):
            if force or _is_stale(fmu, sources, guid):
                _build(name, out, sources, guid)
    except OSError as e:
        raise FmuBuildError(f"building the {name} FMU in {out} failed: {e}") from e
    return fmu


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m fmus.build [engine|ecu|all] [--force]``.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 1 on a build error.
    """
    ap = argparse.ArgumentParser(prog="python -m fmus.build", description="Build the enginebench FMUs.")
    ap.add_argument("which", nargs="?", default="all", choices=[*FMU_NAMES, "all"])
    ap.add_argument("--force", action="store_true", help="rebuild even if up to date")
    args = ap.parse_args(argv)
    names = FMU_NAMES if args.which == "all" else (args.which,)
    try:
        for n in names:
            p = ensure_fmu(n, force=args.force)
            print(f"{n}: {p} (sha256 {sha256_of(p)[:16]})")
    except FmuBuildError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
