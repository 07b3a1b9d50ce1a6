"""Meta-tests of the public surface: every public keyword documented, unknown keywords raise."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

import monitoring

CALLABLES = [getattr(monitoring, n) for n in monitoring.__all__
             if callable(getattr(monitoring, n))
             and not isinstance(getattr(monitoring, n), type)
             or n in ("FaultModel", "StreamingMonitor")]


@pytest.mark.parametrize("obj", CALLABLES, ids=lambda o: o.__name__)
def test_every_parameter_is_documented(obj):
    doc = inspect.getdoc(obj) or ""
    sig = inspect.signature(obj)
    for name in sig.parameters:
        if name == "self":
            continue
        assert name in doc, f"{obj.__name__}: parameter {name!r} not documented"


def test_unknown_keywords_raise():
    from systems import inputs, linear_model

    model = linear_model()
    rng = np.random.default_rng(0)
    u = inputs(100, rng)
    y = model.simulate(u, rng=rng, noise=True)
    with pytest.raises(TypeError):
        monitoring.monitor(model, [monitoring.output_bias("y")], y, u, windw=10)
    with pytest.raises(TypeError):
        monitoring.detection_sample_size(0.1, alpah=0.01)
    with pytest.raises(TypeError):
        monitoring.StreamingMonitor(model, [monitoring.output_bias("y")], burnin=3)


def test_docstring_examples_run():
    import doctest

    from monitoring import _theory

    res = doctest.testmod(_theory, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0 and res.failed == 0, res
