"""``enginebench run --executor dask``: a sweep's runs on a dask LocalCluster give the summaries of
the local pool (the same numbers, in the same order); a --scheduler that does not answer is a
one-line error before anything runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.cli import main
from bench.suite.load import load_runs
from bench.suite.runner import run_suite

from cli_checks import assert_user_error
from short_scenario import CLOG, SHORT


def _strip(suite) -> list[dict]:
    out = []
    for r in suite.runs:
        d = r.to_json_dict()
        for k in ("elapsed", "cached", "outputs"):
            d.pop(k)
        out.append(d)
    return out


@pytest.mark.slow
def test_a_sweep_on_dask_equals_the_local_pool(tmp_path: Path) -> None:
    """The 64-run sweep of issue #10 (16 clog sizes x 4 onsets, one shared baseline)."""
    pytest.importorskip("dask.distributed")
    p = tmp_path / "sweep.yaml"
    gammas = ", ".join(f"{g:.3f}" for g in [0.6 + 0.025 * i for i in range(16)])
    p.write_text(f"name: clog\n{SHORT}{CLOG}monitor:\n  threshold: {{h0_max_factor: 2.0}}\n"
                 f"sweep:\n  faults[0].gamma: [{gammas}]\n  faults[0].onset: [100, 150, 200, 250]\n",
                 encoding="utf-8")
    runs = load_runs(p)
    assert len(runs) == 64
    local = run_suite(runs, out_dir=tmp_path / "local", cache_dir=tmp_path / "cache-local",
                      jobs=2)
    dask = run_suite(runs, out_dir=tmp_path / "dask", cache_dir=tmp_path / "cache-dask",
                     jobs=2, executor="dask")
    assert [r.name for r in dask.runs] == [r.name for r in local.runs]
    assert _strip(dask) == _strip(local)


def test_an_unreachable_scheduler_is_an_error_before_running(tmp_path: Path, capsys,
                                                            monkeypatch: pytest.MonkeyPatch
                                                            ) -> None:
    pytest.importorskip("dask.distributed")
    import bench.distributed as dist

    monkeypatch.setattr(dist, "SCHEDULER_TIMEOUT", 1.0)
    p = tmp_path / "s.yaml"
    p.write_text(f"name: s\n{SHORT}", encoding="utf-8")
    rc = main(["run", str(p), "--out", str(tmp_path / "out"), "--executor", "dask",
               "--scheduler", "tcp://127.0.0.1:9"])
    assert_user_error(capsys, rc, "--scheduler tcp://127.0.0.1:9: cannot connect")
    assert not (tmp_path / "out").exists()


def test_scheduler_needs_dask(tmp_path: Path, capsys) -> None:
    p = tmp_path / "s.yaml"
    p.write_text(f"name: s\n{SHORT}", encoding="utf-8")
    rc = main(["run", str(p), "--out", str(tmp_path / "out"), "--scheduler", "tcp://x:1"])
    assert_user_error(capsys, rc, "--scheduler needs --executor dask")
