"""JSON forms of the identification results (the ``--json`` figures of ``bench identify``).

Plain dicts of lists, numbers and strings, written by ``json.dumps`` with
``allow_nan=False``.  The criterion curve goes out as ``"criterion_curve"`` with
``"criterion"`` naming it (AIC or BIC), and also under the older key ``"aic"`` (the
same list, whatever the criterion: kept so that existing readers of the CLI's JSON
go on working).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ._delays import DelayResult, LagTest
    from ._order import OrderSelection
    from ._results import IdentificationResult, PemRefinement

__all__ = ["identification_to_json", "delay_test_to_json", "refinement_to_json"]


def identification_to_json(res: IdentificationResult) -> dict[str, Any]:
    """Order, delays, criterion curve, terms, past lag, R, delay blocks, tests and refinement."""
    out: dict[str, Any] = {
        "order": res.order,
        "delays": dict(res.delays),
        "criterion_curve": [[n, v] for n, v in res.criterion_curve],
        "aic": [[n, v] for n, v in res.criterion_curve],
        "criterion": res.criterion,
        "selected_terms": list(res.selected_terms),
        "past_lag": res.past_lag,
        "innovation_covariance": res.innovation_covariance.tolist(),
        "output_names": list(res.model.output_names),
        "input_channels": list(res.model.input_channels),
        "delay_blocks": dict(zip(res.model.basis.names, res.model.input_delays)),
        "n_samples": res.n_samples,
        "timings": dict(res.timings),
        "order_at_limit": res.order_at_limit,
        "past_lag_at_limit": res.past_lag_at_limit,
    }
    if res.delay_test is not None:
        out["delay_test"] = delay_test_to_json(res.delay_test)
    if res.refinement is not None:
        out["refinement"] = refinement_to_json(res.refinement, res.order_selection)
    if res.schedule is not None:
        out["delay_schedule"] = res.schedule.to_dict() | {
            "inputs": list(res.schedule.schedule.inputs),
            "max_delay": res.schedule.schedule.max_delay}
    return out


def _lag_tests(tests: Sequence[LagTest]) -> list[dict[str, Any]]:
    return [{"lag": t.lag, "statistic": t.statistic, "df": t.df, "pvalue": t.pvalue}
            for t in tests]


def delay_test_to_json(res: DelayResult) -> dict[str, Any]:
    """A :class:`DelayResult`: each delay with its sequential tests (lag, LR, df, p)."""
    return {
        "names": list(res.names),
        "delays": list(res.delays),
        "capped": list(res.capped),
        "test": res.test,
        "alpha": res.alpha,
        "first_lag": res.first_lag,
        "max_delay": res.max_delay,
        "na": res.na,
        "nb": res.nb,
        "n_eff": res.n_eff,
        "tests": {name: _lag_tests(tests) for name, tests in zip(res.names, res.tests)},
    }


def refinement_to_json(rf: PemRefinement, cva_orders: OrderSelection) -> dict[str, Any]:
    """A :class:`PemRefinement` with the CVA criterion curve it replaced (key ``"cva_aic"``)."""
    return {
        "reason": rf.reason, "fed_back": list(rf.fed_back), "cva_order": rf.cva_order,
        "cva_aic": [[n, v] for n, v in cva_orders.curve()],
        "delay_likelihood": {name: [[c, v] for c, v in cands]
                             for name, cands in rf.delay_likelihood.items()},
        "delay_tests": {
            name: {"delay": fd.delay, "order": fd.order, "identifiable": fd.identifiable,
                   "tests": _lag_tests(fd.tests)}
            for name, fd in rf.delay_tests.items()},
    }
