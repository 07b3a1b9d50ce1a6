"""The identified innovations model as an FMI 2.0 co-simulation FMU (issue #10, part 1).

The FMU simulates, sample by sample, what :meth:`identification.InnovationsModel.simulate`
computes from the same raw input channels (§II-III):

    x(t+1) = Phi x(t) + G w(t) + K nu(t),   y(t) = H x(t) + A w(t) + nu(t) + y_offset

with the model's basis, term scaling and input delay blocks, ``x(0) = 0``, innovations
``nu ~ N(0, R)`` from the FMU's own generator (:mod:`bench.export._rng`) and the fault kinds the
monitor knows (Table II) as inputs.  A model with a delay schedule
(:mod:`identification._schedule`) reads its scheduled terms at ``s - v(s)``, ``s = t - d_j``,
between samples, ``v`` evaluated in C by config.h's ``eval_delay`` (:func:`_schedule_c`, shared
with the monitor FMU) from the faulted channels.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ._fmu import C_DIR, ExportError, FmuVariable, c_array, c_string, model_identifier, pack_fmu
from ._fmu import glue_sources, variables_macro

__all__ = ["build_model_fmu", "model_fmu_variables"]



def _prng_h() -> bytes:
    """The engine FMU's generator (fmus/common/prng.h), the one :mod:`bench.export._rng` mirrors."""
    import fmus

    return (Path(fmus.__file__).resolve().parent / "common" / "prng.h").read_bytes()


def _check_model(model, *, expressions: bool = True) -> None:
    from identification import InnovationsModel, MonomialTerm

    try:
        from identification import ExpressionTerm
    except ImportError:  # an identification package without expression terms
        ExpressionTerm = MonomialTerm
    if not isinstance(model, InnovationsModel):
        raise ExportError(f"model must be an identification.InnovationsModel; got {type(model).__name__}")
    ok = (MonomialTerm, ExpressionTerm) if expressions else (MonomialTerm,)
    bad = [t.name for t in model.basis.terms if not isinstance(t, ok)]
    if bad:
        what = ("monomials and expressions" if expressions else "monomial terms (the model FMU "
                "also takes expression terms)")
        raise ExportError(f"model: basis term(s) {bad} cannot be exported to C; the FMU takes "
                          f"{what}")


def _c_expression(node, col: dict[str, int]) -> str:
    """C for one node of an expression term's tree (identification._expression's grammar)."""
    op = node[0]
    if op == "num":
        return repr(float(node[1]))
    if op == "var":
        return f"ue[{col[node[1]]}]"
    if op == "neg":
        return f"(-{_c_expression(node[1], col)})"
    if op == "pow":
        return f"pow({_c_expression(node[1], col)}, {float(node[2])!r})"
    if op == "call":
        if node[1] not in ("log", "exp", "sqrt"):
            raise ExportError(f"model: function {node[1]!r} has no C translation")
        return f"{node[1]}({_c_expression(node[2], col)})"
    sym = {"add": "+", "sub": "-", "mul": "*", "div": "/"}.get(op)
    if sym is None:
        raise ExportError(f"model: expression node {op!r} has no C translation")
    return f"({_c_expression(node[1], col)} {sym} {_c_expression(node[2], col)})"


def _terms_c(model) -> str:
    """``eval_terms(ue, t)``: every basis term of the (faulted) channels ``ue``.

    Monomials as repeated products in the order of their factors, as
    :meth:`~identification.InnovationsModel.model_inputs` forms them; expression terms as the
    C of their parsed tree (log, exp, sqrt and pow of <math.h>).
    """
    from identification import MonomialTerm

    col = {c: i for i, c in enumerate(model.input_channels)}
    lines = ["static void eval_terms(const double *ue, double *t)\n{\n"]
    if not model.basis.terms:
        lines.append("    (void)ue;\n    (void)t;\n")
    for j, term in enumerate(model.basis.terms):
        if isinstance(term, MonomialTerm):
            factors = [f"ue[{col[c]}]" for c, pw in term.powers for _ in range(pw)]
            code = " * ".join(factors) if factors else "1.0"
        else:
            code = _c_expression(term.tree, col)
        lines.append(f"    t[{j}] = {code}; /* {term.name.replace('*/', '* /')} */\n")
    lines.append("}\n")
    return "".join(lines)


def _schedule_c(model) -> str:
    """``HAS_SCHEDULE``, ``MAXD`` and (with a schedule) ``eval_delay(ue)``: the schedule's
    ``v = clip(c_1 f_1(ue) + ... + c_k f_k(ue), 0, v_max)`` of the channels ``ue``.

    Summed feature by feature in order as :func:`identification._schedule.delay_form` does
    (``v = 0; v += c_1 f_1; ...``, the same bits with ``-ffp-contract=off``); a feature that is
    not finite gives NaN (Python raises a DataError there), and the clip keeps a NaN, so the
    caller's finiteness checks see it.  Shared by the model and the monitor FMU.
    """
    schedule = getattr(model, "delay_schedule", None)
    if schedule is None:
        return "/* no delay schedule: every term is read at its fixed delay block */\n" \
               "#define HAS_SCHEDULE 0\n"
    col = {c: i for i, c in enumerate(model.input_channels)}
    lines = [
        "/* the delay schedule (identification._schedule): scheduled inputs "
        f"{', '.join(schedule.inputs)};\n"
        " * v = clip(sum_k c_k f_k(ue), 0, MAXD) samples, summed in order as delay_form;\n"
        " * NaN when a feature is not finite (the clip keeps a NaN) */\n",
        f"#define HAS_SCHEDULE 1\n#define MAXD {float(schedule.max_delay)!r}\n",
        "static double eval_delay(const double *ue)\n{\n    double v = 0.0, f;\n",
    ]
    for feat, c in zip(schedule.features, schedule.coefficients):
        lines.append(f"    f = {_c_expression(feat.tree, col)}; "
                     f"/* {feat.name.replace('*/', '* /')} */\n")
        lines.append(f"    if (!isfinite(f)) return NAN;\n    v += ({float(c)!r}) * f;\n")
    lines.append("    if (v < 0.0) v = 0.0;\n    if (v > MAXD) v = MAXD;\n    return v;\n}\n")
    return "".join(lines)


def _unique(variables: list[FmuVariable]) -> list[FmuVariable]:
    seen: dict[str, str] = {}
    for v in variables:
        if v.name in seen:
            raise ExportError(f"model: FMU variable name {v.name!r} is used twice ({seen[v.name]} "
                              f"and {v.description}); rename the channel")
        seen[v.name] = v.description
    return variables


def model_fmu_variables(model) -> tuple[FmuVariable, ...]:
    """The variables of the model FMU that :func:`build_model_fmu` writes, in their order.

    Parameters
    ----------
    model : identification.InnovationsModel

    Returns
    -------
    tuple of FmuVariable
        Real inputs: each input channel (start 0), ``bias_<output>`` for each output (0),
        ``gain_<channel>`` (1) and ``bias_<channel>`` (0) for each input channel; Integer
        parameter ``seed`` (1); Boolean parameter ``noise_enable`` (true); Real outputs: each
        output.  Value references are 1, 2, ... in this order.

    Raises
    ------
    ExportError
        Two variables would have the same name (e.g. an input channel called ``seed``).
    """
    _check_model(model)
    ch, outs = model.input_channels, model.output_names
    nc, p = len(ch), len(outs)
    vs: list[FmuVariable] = []

    def add(name, type_, caus, vari, start, desc, slot):
        vs.append(FmuVariable(name=name, value_reference=len(vs) + 1, type=type_, causality=caus,
                              variability=vari, start=start, description=desc, slot=slot))

    for c, name in enumerate(ch):
        add(name, "Real", "input", "continuous", 0.0, f"input channel {name} (raw, as recorded)", c)
    for i, name in enumerate(outs):
        add(f"bias_{name}", "Real", "input", "continuous", 0.0,
            f"fault output_bias: added to output {name}", nc + i)
    for c, name in enumerate(ch):
        add(f"gain_{name}", "Real", "input", "continuous", 1.0,
            f"fault input_gain: the model sees gain_{name} * ({name} - bias_{name})", nc + p + c)
    for c, name in enumerate(ch):
        add(f"bias_{name}", "Real", "input", "continuous", 0.0,
            f"fault input_bias: subtracted from {name} before the basis", 2 * nc + p + c)
    add("seed", "Integer", "parameter", "fixed", 1,
        "innovation seed (splitmix64 / xoshiro256** / Box-Muller, bench/export/_rng.py)", 0)
    add("noise_enable", "Boolean", "parameter", "fixed", 1,
        "draw the innovations nu ~ N(0, R); false: the noise-free simulation", 0)
    for i, name in enumerate(outs):
        add(name, "Real", "output", "continuous", 0.0, f"model output {name}", 3 * nc + p + i)
    return tuple(_unique(vs))


def _config_h(model, ident: str, variables: tuple[FmuVariable, ...]) -> str:
    n, p, m, nc = model.n_states, model.n_outputs, model.n_inputs, len(model.input_channels)
    n1, m1 = max(n, 1), max(m, 1)

    def padded(a: np.ndarray, rows: int, cols: int, cols1: int) -> list[float]:
        out = np.zeros((max(rows, 1), cols1))
        out[:rows, :cols] = np.asarray(a, dtype=float).reshape(rows, cols)
        return out.ravel().tolist()

    names = ", ".join(model.basis.names)
    sched = set(model.scheduled_terms)
    schedule = getattr(model, "delay_schedule", None)
    sched_line = "" if schedule is None else (
        f" * delay schedule on {', '.join(schedule.inputs)}: v = clip("
        + " + ".join(f"{c!r} {f.name}" for f, c in zip(schedule.features, schedule.coefficients))
        + f", 0, {schedule.max_delay!r}); scheduled terms: "
        + ", ".join(model.basis.names[j] for j in sorted(sched)) + "\n").replace("*/", "* /")
    text = [
        "/* config.h - generated by bench/export from an identified innovations model; do not edit.\n",
        f" * outputs: {', '.join(model.output_names)}\n * input channels: {', '.join(model.input_channels)}\n",
        f" * terms (delays): {names} ({', '.join(map(str, model.input_delays))})\n",
        sched_line, " */\n",
        "#ifndef EXPORT_CONFIG_H\n#define EXPORT_CONFIG_H\n\n",
        f"#define MODEL_ID_STRING {c_string(ident)}\n",
        f"#define N_STATES {n}\n#define N_STATES_1 {n1}\n#define N_OUT {p}\n",
        f"#define N_TERMS {m}\n#define N_TERMS_1 {m1}\n#define N_CH {nc}\n",
        f"#define RING {model.max_delay + 1}\n#define SAMPLE_TIME {float(model.sample_time)!r}\n\n",
        "/* slots of the Real, Integer and Boolean variables (model_fmu_variables) */\n",
        f"#define R_U 0\n#define R_YBIAS {nc}\n#define R_GAIN {nc + p}\n#define R_UBIAS {2 * nc + p}\n",
        f"#define R_Y {3 * nc + p}\n#define N_REAL {3 * nc + 2 * p}\n",
        "#define I_SEED 0\n#define N_INTEGER 1\n#define B_NOISE 0\n#define N_BOOLEAN 1\n\n",
        "/* row-major, rows padded to N_STATES_1 / N_TERMS_1 columns */\n",
        c_array("double", "PHI", padded(model.Phi, n, n, n1), per_line=n1),
        c_array("double", "G", padded(model.G, n, m, m1), per_line=m1),
        c_array("double", "H", padded(model.H, p, n, n1), per_line=n1),
        c_array("double", "A", padded(model.A, p, m, m1), per_line=m1),
        c_array("double", "K", padded(model.K, n, p, p), per_line=p),
        "/* lower Cholesky factor of R = L L' */\n",
        c_array("double", "LCHOL", np.linalg.cholesky(model.R).ravel(), per_line=p),
        c_array("double", "YOFF", model.output_offset),
        c_array("double", "TOFF", model.term_offset),
        c_array("double", "TSCALE", model.term_scale),
        c_array("int", "DELAY", model.input_delays, per_line=12),
        "/* 1: the term is read behind the delay schedule's v, at s - v(s), s = k - DELAY */\n",
        c_array("int", "SCHED", [int(j in sched) for j in range(m)], per_line=12),
        "\n/* the basis terms of the faulted channels ue = gain (u - bias) */\n",
        _terms_c(model),
        "\n", _schedule_c(model),
        "\n", variables_macro(list(variables)), "\n#endif\n",
    ]
    return "".join(text)


def build_model_fmu(model, path: str | os.PathLike[str], *, identifier: str | None = None) -> Path:
    """Write the innovations model as an FMI 2.0 co-simulation FMU (binary and source code).

    Parameters
    ----------
    model : identification.InnovationsModel
        A model whose basis terms are monomials or expressions (every model read from a
        file); user-function terms have no C translation.  A delay schedule is read (its
        features are expressions too).
    path : path-like
        The ``.fmu`` to write; its directory must exist.  Written atomically: on any error no
        file is left.
    identifier : str, optional
        ``modelIdentifier`` and name of the shared library (a C identifier); default the file
        name's stem with non-identifier characters replaced by ``_``.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    ExportError
        Not an exportable model, clashing variable names, a bad ``identifier``, or ``path``
        not writable.
    bench.errors.FmuBuildError
        gcc missing or failing.

    Notes
    -----
    Variables: :func:`model_fmu_variables`.  Sample ``k`` lives on the communication point
    ``t_k = startTime + k Ts`` (``Ts`` the model's ``sample_time``, the only communication step
    accepted: any other is fmi2Error with a log message).  An output read at ``t_k`` is

        y(k) = H x(k) + A w(k) + nu(k) + y_offset + bias_<y>,

    with ``w(k)`` from the inputs set at ``t_k`` (direct feedthrough, recomputed after every
    set), and ``fmi2DoStep(t_k, Ts)`` commits sample ``k``: ``x(k+1) = Phi x(k) + G w(k) +
    K nu(k)``.  The faulted channel is ``gain_c (u_c - bias_c)`` before the basis (the
    monitor's Table II: recorded ``u_c`` reads ``bias_c`` high, the plant acts on ``gain_c``
    times it; recorded ``y`` reads ``bias_y`` high).  So "set u(k), get y(k), doStep" over the
    rows of ``u`` gives ``model.simulate(u)`` with the same ``nu``: with ``noise_enable =
    false`` the noise-free simulation, otherwise ``nu = innovation_sequence(model.R, n,
    seed=seed)``.  With a delay schedule a scheduled term ``j`` is ``w_j(k) = (1 - f)
    z_j(s - i) + f z_j(s - i - 1)``, ``s = k - d_j``, ``i = floor(v(s))``, ``f = v(s) - i``, zero
    before the start, ``v`` the schedule of the faulted channels (so a gain on ``rpm`` under
    ``120/rpm`` moves the delay, as ``model.simulate`` of the faulted inputs); a feature that is
    not finite fails the doStep.  A master that reads the outputs after doStep without setting new inputs
    (FMPy's ``simulate_fmu``) sees the delay-0 terms with the inputs held from the previous
    sample.

    Examples
    --------
    >>> from bench.export import build_model_fmu             # doctest: +SKIP
    >>> build_model_fmu(model, "model.fmu")                   # doctest: +SKIP
    PosixPath('model.fmu')
    """
    _check_model(model)
    path = Path(path)
    if path.suffix.lower() != ".fmu":
        raise ExportError(f"{path}: the FMU file must end in .fmu")
    ident = identifier if identifier is not None else model_identifier(path)
    if not ident.isidentifier() or not ident.isascii():
        raise ExportError(f"identifier must be a C identifier; got {ident!r}")
    variables = model_fmu_variables(model)
    sources = {
        **glue_sources(),
        "model.c": (C_DIR / "model.c").read_bytes(),
        "model_data.h": (C_DIR / "model_data.h").read_bytes(),
        "prng.h": _prng_h(),
        "config.h": _config_h(model, ident, variables).encode(),
    }
    desc = (f"Innovations model (enginebench): {model.n_states} states, outputs "
            f"{', '.join(model.output_names)}; inputs {', '.join(model.input_channels)}; "
            f"{model.n_inputs} basis terms with delay blocks"
            + ("" if getattr(model, "delay_schedule", None) is None else
               f" and a delay schedule on {', '.join(model.delay_schedule.inputs)}")
            + f"; sample time {model.sample_time!r} s")
    return pack_fmu(path, ident=ident, description=desc, sources=sources, variables=list(variables),
                    sample_time=float(model.sample_time), feedthrough=True)


def reference_simulation(model, u, *, seed: int = 1, noise: bool = True,
                         faults: dict[str, float] | None = None):
    """What the model FMU outputs on the rows of ``u`` ("set u(k), get y(k), doStep"), in Python.

    Parameters
    ----------
    model : identification.InnovationsModel
    u : (n_samples, n_channels) array_like
        Raw input channels in the model's order.
    seed : int
        The FMU's ``seed``.
    noise : bool
        The FMU's ``noise_enable``.
    faults : dict of str to float, optional
        Constant fault inputs by FMU variable name (``bias_<output>``, ``gain_<channel>``,
        ``bias_<channel>``).

    Returns
    -------
    (n_samples, p) ndarray
        ``model.simulate`` of the faulted channels, plus the response of
        ``x(t+1) = Phi x + K nu, y = H x + nu`` to :func:`innovation_sequence`, plus the
        output biases.
    """
    from identification import lti_states

    _, u = model.check_data(None, u)
    u = u.copy()
    ybias = np.zeros(model.n_outputs)
    known = {v.name for v in model_fmu_variables(model) if v.causality == "input"}
    for name, value in (faults or {}).items():
        if name not in known or name in model.input_channels:
            raise ExportError(f"faults: {name!r} is not a fault input of this model's FMU")
    for c, ch in enumerate(model.input_channels):
        g = (faults or {}).get(f"gain_{ch}", 1.0)
        b = (faults or {}).get(f"bias_{ch}", 0.0)
        u[:, c] = g * (u[:, c] - b)
    for i, out in enumerate(model.output_names):
        ybias[i] = (faults or {}).get(f"bias_{out}", 0.0)
    y = model.simulate(u) + ybias
    if noise:
        from ._rng import innovation_sequence

        nu = innovation_sequence(model.R, u.shape[0], seed=seed)
        y = y + lti_states(model.Phi, nu @ model.K.T) @ model.H.T + nu
    return y
