"""Experiments of §VII and beyond.

Experiments of §VII and beyond, each returning a result dataclass (a JSON-able ``summary``
and typed artefacts for the figures and the report).

* :mod:`~arplace_drake.experiments.common`: :class:`RunSettings`, :func:`trial_seeds`, the
  stored-run helper and Fisher's exact test;
* :mod:`~arplace_drake.experiments.table1`: the exploration strategies (Table I);
* :mod:`~arplace_drake.experiments.table2`: ARPLACE against FIXED (Table II), with two-arm and
  turned-base ARPLACE;
* :mod:`~arplace_drake.experiments.boundaries`: the PDM's and the pooled SVM's boundaries
  at cups they were not fitted to;
* :mod:`~arplace_drake.experiments.heading`: free base heading against facing the cup;
* :mod:`~arplace_drake.experiments.model`: the ARPLACE model (PDM and map calibration);
* :mod:`~arplace_drake.experiments.calibration`: the map's calibration measured on held-out trials;
* :mod:`~arplace_drake.experiments.fixed_sweep`: FIXED at a grid of offsets against ARPLACE.
"""

from arplace_drake.experiments.boundaries import generalisation
from arplace_drake.experiments.calibration import CALIBRATION_PROFILES, CalibrationResult, run_calibration
from arplace_drake.experiments.common import ExperimentError, RunSettings, fisher, run_stored
from arplace_drake.experiments.fixed_sweep import SWEEP_PROFILES, FixedSweepResult, run_fixed_sweep
from arplace_drake.experiments.heading import HEADING_PROFILES, HeadingResult, run_heading
from arplace_drake.experiments.model import fit_arplace_model
from arplace_drake.experiments.table1 import (
    PROFILES,
    Table1Result,
    boundaries_from_table1,
    cross_validate_sigma,
    run_table1,
)
from arplace_drake.experiments.table2 import (
    TABLE2_CUPS,
    TABLE2_PROFILES,
    TABLE2_VARIANCES,
    Table2Result,
    choose_turn,
    run_table2,
    table2_row,
)
from arplace_drake.trials.seeds import trial_seeds

__all__ = [
    "CALIBRATION_PROFILES",
    "HEADING_PROFILES",
    "PROFILES",
    "SWEEP_PROFILES",
    "TABLE2_CUPS",
    "TABLE2_PROFILES",
    "TABLE2_VARIANCES",
    "CalibrationResult",
    "ExperimentError",
    "FixedSweepResult",
    "HeadingResult",
    "RunSettings",
    "Table1Result",
    "Table2Result",
    "boundaries_from_table1",
    "choose_turn",
    "cross_validate_sigma",
    "fisher",
    "fit_arplace_model",
    "generalisation",
    "run_calibration",
    "run_fixed_sweep",
    "run_heading",
    "run_stored",
    "run_table1",
    "run_table2",
    "table2_row",
    "trial_seeds",
]
