"""The ARPLACE model of a robot: a PDM of its success boundaries per arm, and the map's calibration.

What :func:`arplace_drake.probability_map.probability_map`, the ARPLACE systems and the CLI take.
It is learnt by :func:`arplace_drake.experiments.model.fit_arplace_model` (the PDM over Table I's
boundaries, §VI-A, and the calibration on held-out trials) and saved to, and loaded from, one
``.npz`` file: the PDM's arrays, with the calibration in the file's metadata.

A model of one arm names it ``""``: the robot's default arm. A model of several arms (the
order in which a trial's ``arm: either`` tries them) gives a map of "some arm succeeds"; its
calibration, fitted for the first arm alone, is not applied to it.
"""

from __future__ import annotations

import dataclasses
import os
import re

from arplace_drake.errors import ArplaceError, shown
from arplace_drake.learning.calibration import CalibrationError, MapCalibration
from arplace_drake.learning.pdm import PdmError, PointDistributionModel


@dataclasses.dataclass
class ArplaceModel:
    """PDMs by arm (in the order 'either' tries them) and the first arm's map calibration."""

    # The fitted PDM of each arm; "" names the robot's default arm.
    pdms: dict[str, PointDistributionModel]
    # The map calibration (None: the map's values are the Monte-Carlo share itself).
    calibration: MapCalibration | None = None
    # The task the model was learnt for: its spec name (arplace_drake.task.Task.spec_name; "": the cup).
    task: str = ""

    def __post_init__(self):
        if not self.pdms:
            raise PdmError("an ARPLACE model needs the PDM of at least one arm")
        for arm, pdm in self.pdms.items():
            if not isinstance(pdm, PointDistributionModel) or not hasattr(pdm, "W_"):
                raise PdmError(
                    f"the ARPLACE model's arm {shown(arm)} needs a fitted PointDistributionModel, "
                    f"not {type(pdm).__name__}"
                )

    @classmethod
    def of(cls, model: ArplaceModel | PointDistributionModel) -> ArplaceModel:
        """The model itself, or a fitted PDM as the uncalibrated one-arm model it is."""
        if isinstance(model, cls):
            return model
        if isinstance(model, PointDistributionModel):
            return cls({"": model})
        raise TypeError(
            f"an ARPLACE model is an ArplaceModel or a fitted PointDistributionModel, not {type(model).__name__}"
        )

    @property
    def arms(self) -> list[str]:
        """The arms' names, in order."""
        return list(self.pdms)

    @property
    def first(self) -> PointDistributionModel:
        """The first arm's PDM (the one the calibration was fitted for)."""
        return next(iter(self.pdms.values()))

    @property
    def several(self) -> bool:
        """Is this a model of several arms?"""
        return len(self.pdms) > 1

    def save(self, path: str | os.PathLike) -> None:
        """Writes a one-arm model to one .npz file, atomically.

        Raises:
            ArplaceError: a model of several arms (save each arm's model on its own).
        """
        if self.several:
            raise ArplaceError(
                f"{path}: an ARPLACE model of several arms ({', '.join(self.arms)}) is saved one arm "
                f"at a time: ArplaceModel({{arm: pdm}}, calibration).save(...) for each"
            )
        extra = {"calibration": self.calibration.to_dict()} if self.calibration is not None else {}
        if self.task:  # a cup's model file stays as it was before tasks
            extra["task"] = self.task
        self.first.save(path, extra=extra)

    @classmethod
    def load(cls, path: str | os.PathLike) -> ArplaceModel:
        """Reads a model written by :meth:`save` (a PDM file, with its calibration when one was fitted).

        Raises:
            PdmError: as :meth:`PointDistributionModel.read`, or a calibration that is not valid,
                naming the file.
        """
        pdm, meta = PointDistributionModel.read(path)
        try:
            calibration = MapCalibration.from_dict(meta["calibration"]) if "calibration" in meta else None
        except CalibrationError as e:
            raise PdmError(f"{path}: {e}") from None
        except (KeyError, TypeError, ValueError) as e:
            raise PdmError(f"{path}: its calibration lacks or garbles {shown(str(e))}") from None
        task = meta.get("task", "")
        if not isinstance(task, str) or not (
            task == "" or re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]{0,63}(@[0-9a-f]{16})?", task)
        ):
            raise PdmError(f"{path}: its task must be a task's name or NAME@HASH, not {shown(task)}")
        return cls({"": pdm}, calibration, task)
