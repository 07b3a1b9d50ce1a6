"""Checks the command-line tests share."""

from __future__ import annotations

import pytest

__all__ = ["assert_user_error"]


def assert_user_error(capsys: pytest.CaptureFixture[str], rc: int, *parts: str) -> str:
    """A user mistake's outcome: status 2 and one line ``enginebench: error: ...`` on stderr,
    without a traceback, holding every one of ``parts``; returns that line."""
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("enginebench: error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err
    for part in parts:
        assert part in err, err
    return err
