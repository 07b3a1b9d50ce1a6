"""Score-statistic fault monitoring (Larimore, §IV-IX, eqs. 4-20).

Kalman innovations of an identified innovations model, fault
parameterisations as data transformations, efficient score and Fisher
information, the cumulative score statistic W_U = U' I^-1 U, isolation of
simultaneous faults, outliers in the per-sample gradient and detection-time
theory.  Knows nothing of FMUs, YAML or the CLI; imports the model type from
:mod:`identification`.

Public API
----------
Faults (Table II): :func:`output_bias`, :func:`input_bias`, :func:`input_gain`,
:func:`transform` (user map with derivatives), :func:`parse_fault` (``NAME:KIND:CHANNEL``),
:class:`Fault`.

Model functions (eqs. 4-8): :class:`FaultModel` with ``loglike``, ``loglike_obs``,
``score``, ``score_obs``, ``information``, ``information_obs`` (expected or observed) and
``evaluate`` (whitened innovations and their theta-derivatives, :class:`Evaluation`).

Monitoring: :func:`monitor` -> :class:`MonitorResult` (cumulative joint / marginal /
projected ``W_U``, windowed and GLR statistics with :class:`Detection` alarms, outliers
:class:`OutlierReport`, Huber-robust statistic); :class:`StreamingMonitor` (one sample at a
time, C kernel); helpers :func:`quad_inv`, :func:`window_statistic`, :func:`glr_statistic`,
:func:`huber_kappa`.

Alarms and thresholds (§VI-VII): :func:`alarm_episodes` (start, end, peak of each run over
the threshold), :func:`assess_onset` and ``MonitorResult.assess`` (detection delay after a
known onset, false alarms before it), :func:`calibrate` (thresholds at K times the NoFault
maximum, the paper's rule), :func:`block_calibration_test` (is the statistic chi-square on
fault-free samples?), :func:`startup_samples` (the default burn-in).

Theory (eqs. 12, 19-20): :func:`noncentrality`, :func:`detection_sample_size` ->
:class:`DetectionTime`.
"""

from __future__ import annotations

from ._alarms import (
    PAPER_FACTOR,
    STATISTICS,
    AlarmEpisode,
    BlockCalibrationTest,
    Calibration,
    OnsetAssessment,
    alarm_episodes,
    assess_onset,
    block_calibration_test,
    calibrate,
)
from ._errors import MonitoringError, MonitoringWarning, SingularInformationWarning
from ._faults import Fault, input_bias, input_gain, output_bias, parse_fault, transform
from ._monitor import Detection, MonitorResult, OutlierReport, check_information, monitor
from ._score import Evaluation, FaultModel
from ._startup import PAPER_BURN_IN, startup_samples, state_spread
from ._stats import glr_statistic, huber_kappa, projected_statistics, quad_inv, window_statistic
from ._streaming import (STREAM_FAULT_KINDS, StreamingMonitor, StreamKernelLayout,
                         stream_kernel_layout)
from ._theory import DetectionTime, detection_sample_size, noncentrality

__all__ = [
    "AlarmEpisode",
    "BlockCalibrationTest",
    "Calibration",
    "OnsetAssessment",
    "PAPER_BURN_IN",
    "PAPER_FACTOR",
    "STATISTICS",
    "STREAM_FAULT_KINDS",
    "StreamKernelLayout",
    "stream_kernel_layout",
    "alarm_episodes",
    "assess_onset",
    "block_calibration_test",
    "calibrate",
    "check_information",
    "projected_statistics",
    "startup_samples",
    "state_spread",
    "Detection",
    "DetectionTime",
    "Evaluation",
    "Fault",
    "FaultModel",
    "MonitorResult",
    "MonitoringError",
    "MonitoringWarning",
    "OutlierReport",
    "SingularInformationWarning",
    "StreamingMonitor",
    "detection_sample_size",
    "glr_statistic",
    "huber_kappa",
    "input_bias",
    "input_gain",
    "monitor",
    "noncentrality",
    "output_bias",
    "parse_fault",
    "quad_inv",
    "transform",
    "window_statistic",
]
