"""fmus.build: output directory, staleness, atomic write, CLI, source-code FMU, error type."""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys
import zipfile

import fmpy
import pytest

import fmus
from fmus import build

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_public_surface():
    assert fmus.ensure_fmu is build.ensure_fmu and fmus.sha256_of is build.sha256_of
    assert issubclass(fmus.FmuBuildError, RuntimeError)
    with pytest.raises(AttributeError):
        fmus.no_such_name  # noqa: B018


def test_unknown_name_is_a_value_error():
    with pytest.raises(ValueError, match="engine"):
        build.ensure_fmu("turbine")


def test_env_dir_build_then_reuse_then_rebuild_when_stale(tmp_path, monkeypatch):
    monkeypatch.setenv("ENGINEBENCH_FMU_DIR", str(tmp_path / "out"))
    p = build.ensure_fmu("ecu")
    assert p == tmp_path / "out" / "ecu.fmu" and p.exists()
    digest, mtime = build.sha256_of(p), p.stat().st_mtime_ns
    assert build.ensure_fmu("ecu") == p and p.stat().st_mtime_ns == mtime  # up to date: not rebuilt
    os.utime(p, (1_000_000, 1_000_000))  # older than its sources -> rebuilt
    build.ensure_fmu("ecu")
    assert p.stat().st_mtime > 1_000_000
    assert build.sha256_of(p) != "" and len(digest) == 64
    leftovers = [q.name for q in p.parent.iterdir() if q.name.endswith(".tmp")]
    assert leftovers == []


def test_corrupt_fmu_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("ENGINEBENCH_FMU_DIR", str(tmp_path))
    (tmp_path / "ecu.fmu").write_bytes(b"not a zip")
    p = build.ensure_fmu("ecu")
    assert zipfile.is_zipfile(p)


def test_sha256_of(tmp_path):
    f = tmp_path / "x"
    f.write_bytes(b"abc")
    # FIPS 180-2 test vector for "abc"
    assert build.sha256_of(f) == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"


def test_cli(tmp_path):
    env = dict(os.environ, ENGINEBENCH_FMU_DIR=str(tmp_path))
    proc = subprocess.run([sys.executable, "-m", "fmus.build", "ecu"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "ecu:" in proc.stdout and (tmp_path / "ecu.fmu").exists()
    assert proc.stderr == ""
    bad = subprocess.run([sys.executable, "-m", "fmus.build", "nope"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode != 0


def test_compile_error_raises_fmubuilderror(tmp_path, monkeypatch):
    monkeypatch.setenv("ENGINEBENCH_FMU_DIR", str(tmp_path))
    monkeypatch.setenv("CC", "false")  # a "compiler" that always fails
    with pytest.raises(build.FmuBuildError, match="compiling the ecu FMU failed"):
        build.ensure_fmu("ecu", force=True)
    assert not (tmp_path / "ecu.fmu").exists()


def test_variables_def_parser_rejects_bad_lines(tmp_path):
    f = tmp_path / "variables.h"
    f.write_text('VAR(Real, a, 1, input, continuous, exact, 0.0, "furlong", "x")\n')
    with pytest.raises(build.FmuBuildError, match="furlong"):
        build.parse_variables(f)
    f.write_text('VAR(Real, a, 1, input, continuous, exact, 0.0, "s", "x")\n'
                 'VAR(Real, b, 1, input, continuous, exact, 0.0, "s", "y")\n')
    with pytest.raises(build.FmuBuildError, match="duplicate"):
        build.parse_variables(f)


@pytest.mark.parametrize("name", ["engine", "ecu"])
def test_source_code_fmu_compiles_standalone(fmu_paths, tmp_path, name):
    """The sources/ folder of the .fmu builds a working binary with nothing but the FMI headers."""
    with zipfile.ZipFile(fmu_paths[name]) as z:
        z.extractall(tmp_path)
    gcc = shutil.which("gcc")
    assert gcc is not None
    srcs = sorted(str(p) for p in (tmp_path / "sources").glob("*.c"))
    include = os.path.join(os.path.dirname(fmpy.__file__), "c-code")
    out = tmp_path / f"{name}_src.so"
    subprocess.run([gcc, "-std=c99", "-shared", "-fPIC", "-O2", f"-I{include}", f"-I{tmp_path / 'sources'}",
                    *srcs, "-o", str(out), "-lm"], check=True, capture_output=True)
    nm = subprocess.run(["nm", "-D", "--defined-only", str(out)], capture_output=True, text=True, check=True)
    exported = {ln.split()[-1] for ln in nm.stdout.splitlines() if ln.strip()}
    required = {"fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate",
                "fmi2FreeInstance", "fmi2SetupExperiment", "fmi2EnterInitializationMode",
                "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset", "fmi2GetReal", "fmi2GetInteger",
                "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean",
                "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
                "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
                "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
                "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
                "fmi2GetBooleanStatus", "fmi2GetStringStatus"}
    assert required <= exported


@pytest.mark.parametrize("name", ["engine", "ecu"])
def test_binary_exports_only_fmi2_functions(fmu_paths, tmp_path, name):
    """Both FMUs load into one process: only fmi2* symbols are visible, the model code is hidden."""
    with zipfile.ZipFile(fmu_paths[name]) as z:
        so = z.extract(f"binaries/linux64/{name}.so", tmp_path)
    nm = subprocess.run(["nm", "-D", "--defined-only", so], capture_output=True, text=True, check=True)
    names = {ln.split()[-1] for ln in nm.stdout.splitlines() if ln.strip()}
    assert names and all(n.startswith("fmi2") for n in names), sorted(names)


def test_rebuild_of_the_same_sources_is_byte_identical(tmp_path, monkeypatch):
    """The archive is reproducible: no build-time timestamps or checkout file modes inside, so
    the FMU SHA-256 in a dataset's metadata names the sources, not the moment of the build."""
    import time

    monkeypatch.setenv("ENGINEBENCH_FMU_DIR", str(tmp_path / "a"))
    first = build.sha256_of(build.ensure_fmu("ecu", force=True))
    real_time = time.time
    monkeypatch.setattr(time, "time", lambda: real_time() + 86_400.0)  # a build one day later
    monkeypatch.setenv("ENGINEBENCH_FMU_DIR", str(tmp_path / "b"))
    assert build.sha256_of(build.ensure_fmu("ecu", force=True)) == first


def test_built_fmu_is_readable_like_a_normal_file(tmp_path, monkeypatch):
    """Not mkstemp's 0600: a shared ENGINEBENCH_FMU_DIR or install must be readable by others."""
    monkeypatch.setenv("ENGINEBENCH_FMU_DIR", str(tmp_path))
    mask = os.umask(0o022)
    try:
        p = build.ensure_fmu("ecu", force=True)
    finally:
        os.umask(mask)
    assert p.stat().st_mode & 0o777 == 0o644
