"""Score-statistic fault monitoring (Larimore, §IV-IX, eqs. 4-20).

Kalman innovations of an identified innovations model, fault
parameterisations as data transformations, efficient score and Fisher
information, the cumulative score statistic W_U = U' I^-1 U, isolation of
simultaneous faults, outliers in the per-sample gradient and detection-time
theory.  Knows nothing of FMUs, YAML or the CLI; imports the model type from
:mod:`identification`.
"""

from __future__ import annotations

from ._errors import MonitoringError, MonitoringWarning, SingularInformationWarning

__all__ = ["MonitoringError", "MonitoringWarning", "SingularInformationWarning"]
