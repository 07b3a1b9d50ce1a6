"""The engine FMU stands alone: a plain C master (dlopen, own callbacks) reproduces FMPy.

``c_driver/driver.c`` is compiled with gcc against the FMI headers in ``fmpy/c-code``, runs
10 s open loop with fixed inputs and a fixed fpw, and prints CSV; FMPy runs the same
experiment. Both call the same binary, so they must agree to 1e-12 relative (noise included,
same seed).
"""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import zipfile

import fmpy
import numpy as np
import pytest

DRIVER = pathlib.Path(__file__).with_name("c_driver") / "driver.c"
INPUTS = {"TPS": 12.0, "rpm_setpoint": 1500.0, "rpm_start": 1500.0, "fpw": 6.0, "SA": 28.0,
          "VIgnition": 13.5}
SEED = 7
COLUMNS = ["afr", "afr_true", "torque", "maf", "map", "rpm", "Tcool", "Texh", "fpw_eff",
           "transport_delay", "m_film"]


@pytest.fixture(scope="module")
def driver(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    gcc = shutil.which("gcc")
    assert gcc is not None, "gcc is required to build the FMUs and the driver"
    out = tmp_path_factory.mktemp("driver") / "driver"
    include = os.path.join(os.path.dirname(fmpy.__file__), "c-code")
    master = pathlib.Path(__file__).resolve().parents[2] / "fmus" / "master"  # fmi2_master.h
    subprocess.run([gcc, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{include}",
                    f"-I{master}", str(DRIVER), "-o", str(out), "-ldl"], check=True,
                   capture_output=True, text=True)
    return out


def test_c_driver_matches_fmpy(driver, fmu_paths, engine_sim, tmp_path):
    with zipfile.ZipFile(fmu_paths["engine"]) as z:
        z.extract("binaries/linux64/engine.so", tmp_path)
    so = tmp_path / "binaries" / "linux64" / "engine.so"
    args = [str(driver), str(so), engine_sim.md.guid, tmp_path.as_uri(), "10", "0.01", str(SEED)]
    args += [f"{k}={v!r}" for k, v in INPUTS.items()]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0].split(",") == ["t", *COLUMNS]
    c_data = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    assert c_data.shape == (1000, 1 + len(COLUMNS))

    engine_sim.start(seed=SEED, **INPUTS)
    py = engine_sim.run(10.0, 0.01, COLUMNS)
    py_data = np.column_stack([py["t"], *[py[c] for c in COLUMNS]])
    assert np.all(np.isfinite(c_data))
    np.testing.assert_allclose(c_data, py_data, rtol=1e-12, atol=0.0)
    # it is a real trajectory: the noise is on and the state moved
    assert np.std(c_data[:, 1]) > 0.01
