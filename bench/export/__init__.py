"""Identified models and their monitor as FMI 2.0 co-simulation FMUs (issue #10, parts 1-2).

``enginebench export MODEL.json -o MODEL.fmu`` and ``--monitor`` (:mod:`bench.cmd_export`) call
this package.  Both FMUs are C generated from the model (the hand-written templates in
``bench/export/c`` plus a generated ``config.h`` holding the matrices, the basis and the delay
blocks), compiled with gcc as the engine FMU is (``fmus/build.py``), and carry their sources,
so they are also source-code FMUs.

The model FMU (:func:`build_model_fmu`)
---------------------------------------
======================  ========  =========  =======  ==========================================
variable                type      causality  start    meaning
======================  ========  =========  =======  ==========================================
``<channel>``           Real      input      0        each raw input channel of the model
``bias_<output>``       Real      input      0        output_bias fault: added to ``<output>``
``gain_<channel>``      Real      input      1        input_gain fault: the model sees
                                                      ``gain_c (u_c - bias_c)``
``bias_<channel>``      Real      input      0        input_bias fault (same formula)
``seed``                Integer   parameter  1        innovation seed (:func:`innovation_sequence`)
``noise_enable``        Boolean   parameter  true     false: the noise-free simulation
``<output>``            Real      output              each model output
======================  ========  =========  =======  ==========================================

Sample ``k`` is the communication point ``t_k = k Ts`` (``Ts`` = the model's sample time, the
only step accepted): set the inputs of sample k, read ``y(k)`` (direct feedthrough), then
``fmi2DoStep(t_k, Ts)``.  Over the rows of ``u`` this is ``model.simulate(u)`` exactly
(``x(0) = 0``, delay blocks zero-filled) with ``nu = innovation_sequence(model.R, n, seed)``,
or without noise; :func:`reference_simulation` computes it in Python.

The monitor FMU (:func:`build_monitor_fmu`)
-------------------------------------------
Real inputs: each output, then each input channel, as measured (start 0).  Parameters:
``threshold`` (Real, tunable; default the chi-square(d) level at ``alpha``), ``burn_in``
(Integer; default :func:`monitoring.startup_samples`, the batch monitor's steady start).
Outputs: ``W_U`` (joint, eq. 11) and ``W_U[<fault>]`` (marginal) through the last sample, 0
while undefined; Boolean ``valid`` (the information is non-singular) and ``alarm`` (``valid``
and ``W_U > threshold``).  ``fmi2DoStep(t_k, Ts)`` consumes the inputs set for sample k; the
outputs read after it equal ``monitoring.monitor(model, faults, y, u, burn_in=...)``'s
``W_U[k]`` and ``W_marginal[k]`` (``valid`` false where those are NaN).

Public API
----------
:func:`build_model_fmu` (model -> FMU simulating the innovations model, eqs. of §II-III, with
seeded innovations and the monitor's fault kinds as inputs), :func:`model_fmu_variables`
(its variables), :func:`innovation_sequence` and :class:`Xoshiro256` (its noise, bit for bit,
in Python), :func:`reference_simulation` (what the FMU outputs, computed in Python),
:func:`build_monitor_fmu` and :func:`monitor_fmu_variables` (the streaming score monitor,
eqs. 4-12, as an FMU), :class:`ExportError`, :class:`FmuVariable`.
"""

from __future__ import annotations

from ._fmu import ExportError, FmuVariable
from ._model_fmu import build_model_fmu, model_fmu_variables, reference_simulation
from ._monitor_fmu import build_monitor_fmu, monitor_fmu_variables
from ._rng import Xoshiro256, innovation_sequence

__all__ = ["ExportError", "FmuVariable", "Xoshiro256", "build_model_fmu", "build_monitor_fmu",
           "innovation_sequence", "model_fmu_variables", "monitor_fmu_variables",
           "reference_simulation"]
