"""``enginebench identify --focus simulation``: recorded in the model; the monitor is told (#13)."""

from __future__ import annotations

import json

from bench.cli import main

from .test_cli_predict_defects import _data

IDENTIFY = ["--output", "y", "--inputs", "u", "--basis", "linear", "--max-order", "4"]


def test_focus_is_recorded_and_the_monitor_notes_a_simulation_model(tmp_path, capsys):
    data = _data(tmp_path / "own.csv", n=600)
    for focus in ("prediction", "simulation"):
        model = tmp_path / f"{focus}.json"
        rc = main(["identify", str(data), "-o", str(model), *IDENTIFY, "--focus", focus])
        assert rc == 0, capsys.readouterr().err
        assert json.loads(model.read_text())["info"]["focus"] == focus
        capsys.readouterr()
        rc = main(["monitor", str(model), str(data), "--fault", "bias:output_bias:y",
                   "-o", str(tmp_path / f"{focus}_scores.csv")])
        err = capsys.readouterr().err
        assert rc == 0, err
        assert ("--focus simulation" in err) == (focus == "simulation"), err
