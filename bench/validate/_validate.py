"""The validation Monte Carlo of one scenario: detection times against the chi-square theory.

Over ``runs`` replications that differ only in the sensor-noise seed (the excitation stays the
scenario's; :func:`bench.validate.replication_noise_seed`), with the baseline model identified
once on the nominal NoFault twin and kept fixed, the replications' NoFault and fault data are
monitored and compared with the theory of §IV-VII:

- ``W_U(N)`` at a fixed N on the NoFault data against ``chi2(d)`` (eq. 11 under H0) and on the
  fault data against ``ncx2(d, lambda)``, ``lambda = (N_f^2 / N) delta_s`` with ``N_f`` the
  fault samples among the ``N`` scored (``N delta_s`` for a fault present from the first scored
  sample; eq. 19), ``delta_s = dtheta' I_s dtheta`` with ``I_s`` of the nominal NoFault data;
  Kolmogorov-Smirnov (``scipy.stats.kstest``) statistic and p-value, and QQ data;
- the false-alarm rate ``P(W_U(N) > chi2.isf(alpha, d))`` against ``alpha``, with its binomial
  Monte Carlo standard error ``sqrt(alpha (1 - alpha) / R)``;
- the detection probability at the theory's least N (eq. 20) against the power it achieves,
  the first-passage detection times against the least N and the mean path
  ``N = (h - d) / delta_s``;
- the measured slope of ``W_U`` after the onset against ``delta_s``;
- the paper's empirical rule (§VI): threshold ``K x`` the replication's NoFault maximum,
  predicted ``N = threshold / slope``, against the alarm it gives.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import scipy.stats

from ..errors import BenchError

__all__ = ["ValidationResult", "validate", "DEFAULT_RULE_FACTOR", "QQ_POINTS"]

#: K of the empirical rule when the scenario's threshold is not ``h0_max_factor``.
DEFAULT_RULE_FACTOR = 2.0
#: Points of each QQ array (all replications when fewer).
QQ_POINTS = 200


@dataclass(frozen=True, slots=True, kw_only=True)
class ValidationResult:
    """The validation of one scenario (every number in :meth:`to_json_dict`).

    Attributes
    ----------
    scenario, plant : str
    runs : int
        Replications.
    summary_numbers : dict
        The comparisons (module docstring), JSON-ready.
    replications : tuple of dict
        Each replication's numbers, in order.
    elapsed : float
        Seconds (not part of the comparisons: differs between executors).
    """

    scenario: str
    plant: str
    runs: int
    summary_numbers: dict
    replications: tuple[dict, ...]
    elapsed: float = 0.0
    setup: dict = field(default_factory=dict)

    def to_json_dict(self) -> dict:
        return {"scenario": self.scenario, "plant": self.plant, "runs": self.runs,
                **self.summary_numbers, "setup": self.setup, "elapsed": self.elapsed,
                "replications": list(self.replications)}

    def summary(self) -> str:
        """The comparisons in a few lines."""
        s = self.summary_numbers
        h0, fa = s["h0"], s["false_alarm"]
        lines = [f"validate {self.scenario} on the {self.plant} plant: {self.runs} runs "
                 f"({self.elapsed:.1f} s)",
                 f"  H0: W_U({h0['n']}) vs chi2({s['df']}): KS {_f(h0['ks_statistic'])} "
                 f"p {_f(h0['ks_pvalue'])}; mean {_f(h0['mean'])} (theory {s['df']})",
                 f"  false alarms at the chi2 level {_f(fa['level'])}: {_f(fa['rate'])} +- "
                 f"{_f(fa['mc_se'])} (alpha {fa['alpha']:g}, z {_f(fa['z'])}); any alarm on "
                 f"the NoFault record: {_f(fa['any_alarm_rate'])}"]
        f = s.get("fault")
        if f is not None:
            lines.append(f"  fault: W_U({f['n']}) vs ncx2({s['df']}, {_f(f['noncentrality'])}): "
                         f"KS {_f(f['ks_statistic'])} p {_f(f['ks_pvalue'])}; mean "
                         f"{_f(f['mean'])} (theory {_f(f['theory_mean'])})")
            fx = s.get("fault_exact")
            if fx is not None:
                lines.append(f"  fault: W_U({fx['n']}) vs ncx2({s['df']}, "
                             f"{_f(fx['noncentrality'])}) of the exact mean shift: KS "
                             f"{_f(fx['ks_statistic'])} p {_f(fx['ks_pvalue'])}")
                if "detection" in fx:
                    dx = fx["detection"]
                    lines.append(f"  detection at the least N against that law's power "
                                 f"{_f(fx['power_at_least_n'])}: {_f(dx['rate'])} +- "
                                 f"{_f(dx['mc_se'])} (z {_f(dx['z'])})")
            d = s["detection"]
            lines.append(f"  detection at the least N {d['least_n']}: {_f(d['probability'])} "
                         f"+- {_f(d['mc_se'])} (power {_f(d['achieved_power'])}, z "
                         f"{_f(d['z'])}); first passage median {_f(d['first_passage']['median'])}"
                         f" samples (mean path {_f(d['mean_path_n'])})")
            sl = s["slope"]
            lines.append(f"  slope / delta_s {_f(sl['ratio_mean'])} +- {_f(sl['ratio_sd'])} "
                         f"(delta_s {_f(sl['delta_s'])})")
            if sl.get("delta_exact"):
                lines.append(f"  slope / delta_exact {_f(sl['ratio_exact_mean'])} +- "
                             f"{_f(sl['ratio_exact_sd'])} (delta_exact of the exact mean shift "
                             f"{_f(sl['delta_exact'])}; delta_s / delta_exact "
                             f"{_f(sl['delta_s_over_exact'])})")
            r = s["rule"]
            lines.append(f"  rule {r['factor']:g} x H0 max: threshold {_f(r['threshold']['mean'])}"
                         f" +- {_f(r['threshold']['sd'])}; N = threshold / slope "
                         f"{_f(r['predicted_samples']['mean'])} +- "
                         f"{_f(r['predicted_samples']['sd'])}; alarm "
                         f"{_f(r['detection_samples']['mean'])} +- "
                         f"{_f(r['detection_samples']['sd'])} samples")
        return "\n".join(lines)


def _f(x: Any) -> str:
    return "n/a" if x is None else f"{x:.4g}"


def _spread(values: list[float | None]) -> dict[str, Any]:
    v = np.array([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return {"n": 0, "mean": None, "sd": None, "median": None, "q05": None, "q95": None}
    return {"n": int(v.size), "mean": float(v.mean()),
            "sd": float(v.std(ddof=1)) if v.size > 1 else None,
            "median": float(np.median(v)), "q05": float(np.quantile(v, 0.05)),
            "q95": float(np.quantile(v, 0.95))}


def _ks(values: list[float | None], dist: Any) -> dict[str, Any]:
    v = np.sort(np.array([x for x in values if x is not None], dtype=float))
    if v.size < 2:
        return {"ks_statistic": None, "ks_pvalue": None, "qq": None, "mean": None, "var": None}
    res = scipy.stats.kstest(v, dist.cdf)
    pick = np.unique(np.linspace(0, v.size - 1, min(QQ_POINTS, v.size)).round().astype(int))
    probs = (pick + 0.5) / v.size
    return {"ks_statistic": float(res.statistic), "ks_pvalue": float(res.pvalue),
            "mean": float(v.mean()), "var": float(v.var(ddof=1)),
            "qq": {"probability": probs.tolist(), "theoretical": dist.ppf(probs).tolist(),
                   "empirical": v[pick].tolist()}}


def _rate(hits: int, n: int, p0: float) -> dict[str, Any]:
    se = math.sqrt(p0 * (1 - p0) / n) if n else None
    rate = hits / n if n else None
    return {"count": hits, "n": n, "rate": rate, "mc_se": se,
            "z": None if rate is None or not se else (rate - p0) / se}


def validate(path: str | Path, *, runs: int, jobs: int = 1, executor: str = "local",
             scheduler: str | None = None, cache_dir: str | Path | None = None,
             fixed_n: int | None = None, model_path: str | Path | None = None,
             surrogate_backend: str = "model",
             on_done: Callable[[int], None] | None = None) -> ValidationResult:
    """The validation Monte Carlo of the scenario file ``path`` (module docstring).

    Parameters
    ----------
    path : path
        One scenario (a file with one run).
    runs : int
        Replications (>= 1), noise seeds ``replication_noise_seed(seed, r)``, r = 1..runs.
    jobs, executor, scheduler
        Where the replications run (:func:`bench.validate.run_replications`).
    cache_dir : path, optional
        The suite's cache for the baseline's data and model (default: a temporary one).
    fixed_n : int, optional
        The N of the KS tests; default the theory's least N (the scored NoFault samples
        without a fault), capped at the samples there are.
    model_path : path, optional
        The baseline model file to use instead of the scenario's baseline (``--model``).
    surrogate_backend : {'model', 'fmu'}
        How the surrogate plant simulates the model (:func:`bench.validate.surrogate_simulator`).

    Raises
    ------
    BenchError
        ``runs`` < 1, a sweep file, the scenario errors of ``enginebench run``.
    """
    import tempfile

    from monitoring import MonitoringError, detection_sample_size, noncentrality

    from ..faults import monitor_fault
    from ..suite.checks import check_applicable
    from ..suite.load import load_runs
    from ..suite.runner import check_plants
    from ..suite.measure import POWER, _score, monitor_faults
    from ..suite.spec import PlantSpec
    from ..suite.cache import digest
    from ._executors import preflight, run_replications
    from ._replicate import Job, onset_index

    if isinstance(runs, bool) or int(runs) != runs or runs < 1:
        raise BenchError(f"--runs must be a positive integer; got {runs!r}")
    path = Path(path)
    all_runs = load_runs(path)
    if len(all_runs) != 1:
        raise BenchError(f"{path}: validate takes one scenario; this file is a sweep of "
                         f"{len(all_runs)} (validate one point: its own file)")
    run = all_runs[0]
    check_applicable(run)
    check_plants([run])
    given = _load_model(model_path, run.scenario.sample_time) if model_path is not None else None
    preflight(executor, scheduler, jobs)
    from ._plant import SURROGATE_BACKENDS

    if surrogate_backend not in SURROGATE_BACKENDS:
        raise BenchError(f"--surrogate must be one of {', '.join(SURROGATE_BACKENDS)}; got "
                         f"{surrogate_backend!r}")
    plant: PlantSpec = run.scenario.sections.get("plant") or PlantSpec()
    t0 = time.perf_counter()
    from ..suite.runner import Worker

    tmp = tempfile.TemporaryDirectory(prefix="enginebench-validate-") if cache_dir is None \
        else None
    cache = Path(tmp.name) if tmp is not None else Path(cache_dir)  # type: ignore[arg-type]
    worker = Worker(cache, cache)
    try:
        if given is None:
            model, nofault, _, _ = worker._baseline(run)
            nominal = nofault.get()
        else:
            model, nominal = given, worker._dataset(replace(run.scenario, faults=())).get()
    finally:
        worker.close()
        if tmp is not None:
            tmp.cleanup()
    from ..suite.measure import check_fault_channels

    check_fault_channels(run, tuple(model.output_names), tuple(model.input_channels),
                         what="the baseline model")
    faults = monitor_faults(run)
    base = _score(model, faults, nominal, run, "baseline's fault-free")
    d, h, alpha = int(base.df), float(base.chi2_threshold), float(base.alpha)
    dtheta = np.zeros(d)
    for f in run.scenario.faults:
        param, theta_star = monitor_fault(f)
        for a, mf in enumerate(faults):
            if (mf.kind, mf.channel) == (param.kind, param.channel):
                dtheta[a] = theta_star - param.null_value
    delta_s = float(noncentrality(dtheta, base.information_per_sample)) if d else 0.0
    least = mean_path = achieved = None
    if run.scenario.faults and delta_s > 0:
        try:
            det = detection_sample_size(delta_s, df=d, threshold=h, power=POWER)
            least, mean_path, achieved = (int(det.n_samples), float(det.mean_path),
                                          float(det.achieved_power))
        except MonitoringError:
            pass
    scored = int(base.n_used[-1])
    k0 = onset_index(run, base) if run.scenario.faults else None
    fault_room = None if k0 is None else base.time.size - k0
    room = scored if fault_room is None else min(scored, fault_room)
    if fixed_n is None:
        n_fixed = room if least is None else max(1, min(least, room))
    else:
        if isinstance(fixed_n, bool) or int(fixed_n) != fixed_n or not 1 <= fixed_n <= room:
            raise BenchError(f"--fixed-n must be an integer in 1..{room} (the scored samples "
                             f"there are); got {fixed_n!r}")
        n_fixed = int(fixed_n)
    rule = run.monitor.threshold
    factor = rule.h0_max_factor if rule.h0_max_factor is not None else DEFAULT_RULE_FACTOR
    model_dict = model.to_dict()
    job = Job(key=digest({"source": str(path.resolve()), "text": run.scenario.text,
                          "model": model_dict, "n": n_fixed, "least": least,
                          "plant": plant.kind, "backend": surrogate_backend})[:32],
              source=str(path.resolve()), index=0, model=model_dict, plant=plant.kind,
              inputs=nominal if plant.kind == "surrogate" else None, n_fixed=n_fixed,
              least_n=least, rule_factor=float(factor), surrogate_backend=surrogate_backend)
    reps = run_replications(job, range(1, runs + 1), executor=executor, jobs=jobs,
                            scheduler=scheduler, on_done=on_done)
    numbers = _summarise(reps, d=d, h=h, alpha=alpha, delta_s=delta_s, least=least,
                         achieved=achieved, mean_path=mean_path, n_fixed=n_fixed,
                         factor=float(factor), has_fault=bool(run.scenario.faults))
    setup = {"source": str(path), "seed": run.scenario.seed, "injection": run.scenario.injection,
             "sample_time": float(run.scenario.sample_time),
             "faults": [f.kind for f in run.scenario.faults],
             "monitor_faults": list(base.fault_names), "burn_in": int(base.burn_in),
             "model_order": int(model.n_states), "information_per_sample":
             base.information_per_sample.tolist(), "dtheta": dtheta.tolist(),
             "nominal_h0_max": float(np.nanmax(base.W_U)),
             "noise_seeds": "replication_noise_seed(seed, r), r = 1..runs",
             "surrogate_backend": surrogate_backend if plant.kind == "surrogate" else None}
    return ValidationResult(scenario=run.name, plant=plant.kind, runs=runs,
                            summary_numbers=numbers, replications=tuple(reps),
                            elapsed=time.perf_counter() - t0, setup=setup)


def _load_model(path: str | Path, sample_time: float) -> Any:
    """The ``--model`` file, checked: a one-line error naming it when it is not a model."""
    from identification import IdentificationError, InnovationsModel

    try:
        model = InnovationsModel.load(path)
    except IdentificationError as exc:
        raise BenchError(f"--model {path}: {' '.join(str(exc).split())}") from None
    except (OSError, ValueError) as exc:
        raise BenchError(f"--model {path}: not a model file ({exc})") from None
    if not math.isclose(model.sample_time, sample_time, rel_tol=1e-9):
        raise BenchError(f"--model {path}: the model's sample time is {model.sample_time:g} s; "
                         f"the scenario's is {sample_time:g} s")
    return model


def _summarise(reps: list[dict], *, d: int, h: float, alpha: float, delta_s: float,
               least: int | None, achieved: float | None, mean_path: float | None,
               n_fixed: int, factor: float, has_fault: bool) -> dict[str, Any]:
    R = len(reps)
    h0_vals = [r["h0_fixed"] for r in reps]
    h0 = {"n": n_fixed, "distribution": f"chi2({d})",
          **_ks(h0_vals, scipy.stats.chi2(d)), "theory_mean": float(d),
          "theory_var": float(2 * d), "max": _spread([r["h0_max"] for r in reps])}
    valid = [v for v in h0_vals if v is not None]
    fa = {"level": h, "alpha": alpha, **_rate(sum(v > h for v in valid), len(valid), alpha),
          "any_alarm_rate": sum(r["h0_alarm"] for r in reps) / R}
    out: dict[str, Any] = {"df": d, "chi2_level": h, "h0": h0, "false_alarm": fa}
    if not has_fault:
        return out
    totals = {r.get("fault_fixed_n_total") for r in reps} - {None}
    n_total = max(totals) if totals else n_fixed
    lam = n_fixed ** 2 / n_total * delta_s
    dist = scipy.stats.ncx2(d, lam) if lam > 0 else scipy.stats.chi2(d)
    out["fault"] = {"n": n_fixed, "n_scored": n_total, "noncentrality": lam,
                    "distribution": f"ncx2({d}, {lam:.6g})",
                    **_ks([r.get("fault_fixed") for r in reps], dist),
                    "theory_mean": d + lam, "theory_var": 2 * (d + 2 * lam)}
    exact = next((r["exact"] for r in reps if r.get("exact")), None)
    lam_x = None if exact is None else exact["noncentrality"]
    if lam_x is not None:
        dist_x = scipy.stats.ncx2(d, lam_x) if lam_x > 0 else scipy.stats.chi2(d)
        out["fault_exact"] = {
            "n": n_fixed, "noncentrality": lam_x, "distribution": f"ncx2({d}, {lam_x:.6g})",
            "delta_exact": exact["delta"], "from": "replication 1's fault record and its twin",
            **_ks([r.get("fault_fixed") for r in reps], dist_x),
            "theory_mean": d + lam_x, "theory_var": 2 * (d + 2 * lam_x)}
    at_least = [r.get("fault_at_least_n") for r in reps]
    got = [v for v in at_least if v is not None]
    det = _rate(sum(v > h for v in got), len(got), achieved if achieved is not None else 0.5)
    first = [r.get("detection_samples") for r in reps]
    detected = [x for x in first if x is not None]
    if lam_x is not None and least is not None and n_fixed == least and got:
        # the power at the least N under the exact mean shift's noncentrality (W_U there is
        # the fixed-N value, whose exact law is out["fault_exact"]'s)
        p_x = float(dist_x.sf(h))
        out["fault_exact"]["power_at_least_n"] = p_x
        out["fault_exact"]["detection"] = _rate(det["count"], det["n"], p_x)
    out["detection"] = {
        "least_n": least, "target_power": 0.9, "achieved_power": achieved,
        "mean_path_n": mean_path, "probability": det["rate"], "count": det["count"],
        "n": det["n"], "mc_se": det["mc_se"], "z": det["z"],
        "first_passage": {**_spread(first), "detected": len(detected),
                          "fraction_by_least_n": (None if least is None or not R
                                                  else sum(x <= least for x in detected) / R)}}
    slopes = [r.get("slope") for r in reps]
    ratios = [None if s is None or delta_s <= 0 else s / delta_s for s in slopes]
    sp, rp = _spread(slopes), _spread(ratios)
    out["slope"] = {"delta_s": delta_s, "mean": sp["mean"], "sd": sp["sd"],
                    "se": None if sp["sd"] is None else sp["sd"] / math.sqrt(sp["n"]),
                    "ratio_mean": rp["mean"], "ratio_sd": rp["sd"], "ratio": rp}
    dx = None if exact is None else exact["delta"]
    if dx:
        rx = _spread([None if s is None else s / dx for s in slopes])
        out["slope"].update({"delta_exact": dx, "ratio_exact_mean": rx["mean"],
                             "ratio_exact_sd": rx["sd"],
                             "delta_s_over_exact": delta_s / dx})
    pred = [r.get("rule_predicted_samples") for r in reps]
    actual = [r.get("rule_detection_samples") for r in reps]
    ratio = [None if p is None or a is None else a / p for p, a in zip(pred, actual)]
    out["rule"] = {"factor": factor, "threshold": _spread([r.get("rule_threshold") for r in reps]),
                   "predicted_samples": _spread(pred), "detection_samples": _spread(actual),
                   "detected": sum(a is not None for a in actual),
                   "detection_over_predicted": _spread(ratio)}
    return out
