"""The streaming score-statistic monitor as an FMI 2.0 co-simulation FMU (issue #10, part 2).

The per-sample recursion is the C kernel of :class:`monitoring.StreamingMonitor`
(``monitoring/_stream_kernel.c``, packed into the FMU's sources unchanged) with its integer and
double parameters laid out exactly as ``StreamingMonitor._setup_c`` lays them out: the Kalman
innovations with the model's K, the sensitivity recursions of each fault, the cumulative score
U and expected information I after the burn-in, and ``W_U = U' I^-1 U`` (eqs. 4-12).  With a
delay schedule each kernel input row is the raw channels followed by the schedule's ``v(t)``,
evaluated in C (config.h's ``eval_delay``, as ``StreamingMonitor._with_delay`` in numpy); a fault
on a channel the schedule's features read is refused, as the streaming monitor refuses it.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ._fmu import C_DIR, ExportError, FmuVariable, c_array, c_string, model_identifier, pack_fmu
from ._fmu import glue_sources, variables_macro
from ._model_fmu import _check_model, _schedule_c

__all__ = ["build_monitor_fmu", "monitor_fmu_variables"]


def _check_faults(model, faults) -> tuple:
    from monitoring import STREAM_FAULT_KINDS, Fault, MonitoringError
    from monitoring._faults import check_model_faults

    try:
        faults = check_model_faults(faults, model)
    except MonitoringError as exc:
        raise ExportError(f"--fault: {exc}") from None
    bad = [f.name for f in faults
           if not isinstance(f, Fault) or f.kind not in STREAM_FAULT_KINDS]
    if bad:
        raise ExportError(f"--fault: fault(s) {bad} are user transforms; the monitor FMU covers "
                          f"{sorted(STREAM_FAULT_KINDS)}")
    return faults


def monitor_fmu_variables(model, faults: Sequence) -> tuple[FmuVariable, ...]:
    """The variables of the monitor FMU that :func:`build_monitor_fmu` writes, in their order.

    Parameters
    ----------
    model : identification.InnovationsModel
    faults : sequence of monitoring.Fault

    Returns
    -------
    tuple of FmuVariable
        Real inputs: each output, then each input channel (the measured data, start 0); Real
        parameter ``threshold`` (tunable); Integer parameter ``burn_in`` (fixed); Real outputs
        ``W_U`` and ``W_U[<fault>]`` (marginal, per fault); Boolean outputs ``alarm`` and
        ``valid``.  Value references 1, 2, ... in this order.
    """
    _check_model(model, expressions=False)
    faults = _check_faults(model, faults)
    p, nc = model.n_outputs, len(model.input_channels)
    vs: list[FmuVariable] = []

    def add(name, type_, caus, vari, start, desc, slot):
        vs.append(FmuVariable(name=name, value_reference=len(vs) + 1, type=type_, causality=caus,
                              variability=vari, start=start, description=desc, slot=slot))

    for i, name in enumerate(model.output_names):
        add(name, "Real", "input", "continuous", 0.0, f"measured output {name}", i)
    for c, name in enumerate(model.input_channels):
        add(name, "Real", "input", "continuous", 0.0, f"measured input channel {name}", p + c)
    add("threshold", "Real", "parameter", "tunable", 0.0, "alarm when W_U > threshold", p + nc)
    add("burn_in", "Integer", "parameter", "fixed", 0,
        "samples at the start excluded from U and I (the steady-state start-up)", 0)
    add("W_U", "Real", "output", "continuous", 0.0,
        "joint statistic U' I^-1 U through the last sample (eq. 11); 0 while not valid", p + nc + 1)
    for a, f in enumerate(faults):
        add(f"W_U[{f.name}]", "Real", "output", "continuous", 0.0,
            f"marginal statistic U_a^2 / I_aa of {f.description}; 0 while I_aa = 0", p + nc + 2 + a)
    add("alarm", "Boolean", "output", "discrete", 0, "valid and W_U > threshold", 1)
    add("valid", "Boolean", "output", "discrete", 0,
        "the information matrix is non-singular (after the burn-in), so W_U is defined", 0)
    seen: set[str] = set()
    for v in vs:
        if v.name in seen:
            raise ExportError(f"model: FMU variable name {v.name!r} is used twice; rename the "
                              "channel or the fault")
        seen.add(v.name)
    return tuple(vs)


def build_monitor_fmu(model, faults: Sequence, path: str | os.PathLike[str], *,
                      threshold: float | None = None, burn_in: int | None = None,
                      alpha: float = 0.01, identifier: str | None = None) -> Path:
    """Write the streaming score monitor of ``model`` and ``faults`` as an FMI 2.0 CS FMU.

    Parameters
    ----------
    model : identification.InnovationsModel
    faults : sequence of monitoring.Fault
        ``output_bias``, ``input_bias`` or ``input_gain`` faults (``monitoring.parse_fault``).
    path : path-like
        The ``.fmu`` to write (atomically; nothing is left on an error).
    threshold : float, optional
        Start value of the ``threshold`` parameter; default the chi-square(d) level at
        ``alpha``, as :func:`monitoring.monitor`'s cumulative threshold.
    burn_in : int, optional
        Start value of ``burn_in``; default :func:`monitoring.startup_samples` (the batch
        monitor's steady-state start).
    alpha : float
        Level of the default threshold.
    identifier : str, optional
        ``modelIdentifier`` (default from the file name).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ExportError
        A fault on a channel the model lacks or that the model's delay schedule reads, a user
        transform, a non-monomial basis term, a bad threshold, burn-in or identifier, or
        ``path`` not writable.
    bench.errors.FmuBuildError
        gcc missing or failing.

    Notes
    -----
    Variables: :func:`monitor_fmu_variables`.  ``fmi2DoStep(t_k, Ts)`` consumes the inputs set
    for sample ``k`` (outputs and input channels as measured); the outputs read after it are
    the statistics through sample ``k``: ``W_U(k)`` of ``monitoring.monitor(model, faults, y,
    u, burn_in=burn_in).W_U[k]`` and ``U_a(k)^2 / I_aa(k)`` its ``W_marginal[k]``, ``valid``
    false where the batch value is NaN (then 0 is output).  FMPy's ``simulate_fmu`` therefore
    records sample ``k``'s statistics at ``t_(k+1)``.
    """
    import scipy.stats

    from monitoring import MonitoringError, startup_samples

    _check_model(model, expressions=False)
    faults = _check_faults(model, faults)
    path = Path(path)
    if path.suffix.lower() != ".fmu":
        raise ExportError(f"{path}: the FMU file must end in .fmu")
    if not (0 < alpha < 1):
        raise ExportError(f"alpha must be in (0, 1); got {alpha!r}")
    if threshold is None:
        threshold = float(scipy.stats.chi2.isf(alpha, len(faults)))
    if not (np.isfinite(threshold) and threshold >= 0):
        raise ExportError(f"--threshold must be a finite number >= 0; got {threshold!r}")
    if burn_in is None:
        try:
            burn_in = startup_samples(model)
        except MonitoringError as exc:
            raise ExportError(f"model: {exc}") from None
    if int(burn_in) != burn_in or burn_in < 0:
        raise ExportError(f"burn_in must be a non-negative integer; got {burn_in!r}")
    ident = identifier if identifier is not None else model_identifier(path)
    if not ident.isidentifier() or not ident.isascii():
        raise ExportError(f"identifier must be a C identifier; got {ident!r}")
    variables = list(monitor_fmu_variables(model, faults))
    variables = [v if v.name not in ("threshold", "burn_in") else
                 FmuVariable(name=v.name, value_reference=v.value_reference, type=v.type,
                             causality=v.causality, variability=v.variability,
                             start=float(threshold) if v.name == "threshold" else int(burn_in),
                             description=v.description, slot=v.slot) for v in variables]
    from monitoring import stream_kernel_layout

    layout = stream_kernel_layout(model, faults, int(burn_in))
    ip, dp = layout.ip.tolist(), layout.dp.tolist()
    p, nc, d = model.n_outputs, len(model.input_channels), len(faults)
    config = "".join([
        "/* config.h - generated by bench/export: the monitor of an identified model; do not edit.\n",
        f" * faults: {', '.join(f.description for f in faults)}\n */\n",
        "#ifndef EXPORT_CONFIG_H\n#define EXPORT_CONFIG_H\n\n",
        f"#define MODEL_ID_STRING {c_string(ident)}\n",
        f"#define SAMPLE_TIME {float(model.sample_time)!r}\n#define N_FAULTS {d}\n",
        f"#define N_IP {len(ip)}\n#define N_ST {layout.n_state}\n#define N_KOUT {layout.n_out}\n",
        f"/* offset of U in the kernel state (I follows) */\n#define ST_U {layout.u_offset}\n",
        f"#define N_CH {nc}\n#define R_YIN 0\n#define R_UIN {p}\n#define R_THRESHOLD {p + nc}\n#define R_W {p + nc + 1}\n",
        f"#define N_REAL {p + nc + 2 + d}\n#define I_BURN_IN 0\n#define N_INTEGER 1\n",
        "#define B_VALID 0\n#define B_ALARM 1\n#define N_BOOLEAN 2\n\n",
        "/* eb_stream_run's parameters (monitoring/_stream_kernel.c; ip[6] = burn_in is set\n"
        " * from the parameter at initialisation) */\n",
        c_array("int", "IP", ip, per_line=12),
        c_array("double", "DP", dp),
        "\n/* each kernel input row: the N_CH raw channels, then (HAS_SCHEDULE) v(t) of them */\n",
        _schedule_c(model),
        "\n", variables_macro(variables), "\n#endif\n",
    ])
    import monitoring

    kernel = (Path(monitoring.__file__).resolve().parent / "_stream_kernel.c").read_bytes()
    sources = {
        **glue_sources(),
        "monitor.c": (C_DIR / "monitor.c").read_bytes(),
        "model_data.h": (C_DIR / "model_data.h").read_bytes(),
        "stream_kernel.c": kernel,
        "config.h": config.encode(),
    }
    desc = (f"Score-statistic monitor (enginebench) of an innovations model with outputs "
            f"{', '.join(model.output_names)}; faults {', '.join(f.description for f in faults)}")
    return pack_fmu(path, ident=ident, description=desc, sources=sources, variables=variables,
                    sample_time=float(model.sample_time), feedthrough=False)
