"""Per-doStep CPU cost of the engine and ECU FMUs in C, without Python in the loop.

Compiles ``benchmarks/c/bench_step.c`` (a dlopen master) against FMPy's FMI headers, runs
20,000 communication steps of 10 ms at three operating points and prints the cost per
doStep of each FMU (process CPU time).  Figures measured on the 2-core development machine:
engine ~3.2 us per 10 ms doStep (~310 ns per 1 ms RK4 step), ecu ~0.5 us.

Run: python benchmarks/bench_fmu_step.py [--steps N]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import fmpy
from fmpy import read_model_description

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fmus import ensure_fmu  # noqa: E402

SOURCE = Path(__file__).with_name("c") / "bench_step.c"
POINTS = [(0.0, 650.0), (15.0, 2000.0), (100.0, 4000.0)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    args = ap.parse_args(argv)
    fmus = {name: ensure_fmu(name) for name in ("engine", "ecu")}
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "bench_step"
        include = os.path.join(os.path.dirname(fmpy.__file__), "c-code")
        subprocess.run(["gcc", "-std=c99", "-O2", "-D_POSIX_C_SOURCE=200809L", f"-I{include}",
                        str(SOURCE), "-o", str(exe), "-ldl"], check=True)
        sos, guids = {}, {}
        for name, path in fmus.items():
            with zipfile.ZipFile(path) as z:
                sos[name] = z.extract(f"binaries/linux64/{name}.so", Path(tmp) / name)
            guids[name] = read_model_description(str(path)).guid
        print(f"{'TPS %':>6} {'rpm':>6} {'engine us/doStep':>17} {'ecu us/doStep':>14}")
        for tps, rpm in POINTS:
            out = subprocess.run([str(exe), sos["engine"], guids["engine"], sos["ecu"], guids["ecu"],
                                  str(args.steps), str(tps), str(rpm)],
                                 capture_output=True, text=True, check=True).stdout.split()
            print(f"{tps:6.1f} {rpm:6.0f} {float(out[1]):17.2f} {float(out[3]):14.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
