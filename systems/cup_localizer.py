"""Cup perception as Drake systems: a simulated camera and a Kalman-filter localiser."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from arplace_drake import frames
from arplace_drake.config import TablePose
from arplace_drake.localization import CameraConfig, make_filter, observation_sigma, observe
from arplace_drake.task import load_task


class CupCamera(LeafSystem):
    """Noisy observations of the cup whose noise grows with the camera's distance.

    The noise is an input (standard normal, e.g. from a ``RandomSource``), so the system is
    deterministic and Drake's random-source seeding decides the draws.

    Ports and their frames: ``true_cup`` (2) is the cup's (x, y) in the **table-top frame**,
    ``camera_position`` (3) the camera's position in the **world frame**, ``noise`` (2)
    standard normal; ``observation`` (2) is in the table-top frame and ``observation_sigma``
    (1) its standard deviation, metres. The distance between the two is taken in the world,
    with the table's pose given here.

    .. pydrake_system::
        name: CupCamera
        input_ports:
        - true_cup
        - camera_position
        - noise
        output_ports:
        - observation
        - observation_sigma
    """

    def __init__(
        self,
        camera: CameraConfig | None = None,
        cup_height: float | None = None,
        table: TablePose | None = None,
        task=None,
    ):
        super().__init__()
        self.set_name("cup_camera")  # a readable default name, as Drake's own systems have
        self._camera = camera or CameraConfig()
        self._task = load_task(task)
        # The cup's (the task object's) centre above the floor, where the camera looks.
        self._cup_height = (
            cup_height if cup_height is not None else self._task.surface_height + self._task.object_height / 2
        )
        self._table = table or TablePose()
        self._true = self.DeclareVectorInputPort("true_cup", 2)
        self._cam = self.DeclareVectorInputPort("camera_position", 3)
        self._noise = self.DeclareVectorInputPort("noise", 2)
        self.DeclareVectorOutputPort("observation", 2, self._CalcObservation)
        self.DeclareVectorOutputPort("observation_sigma", 1, self._CalcSigma)

    def _sigma(self, context) -> float:
        p = np.append(frames.table_to_world(self._table, self._true.Eval(context), self._task.X_FS), self._cup_height)
        return observation_sigma(self._camera, np.linalg.norm(p - self._cam.Eval(context)))

    def _CalcObservation(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._true.Eval(context) + self._sigma(context) * self._noise.Eval(context))

    def _CalcSigma(self, context, output: BasicVector) -> None:
        output.SetFromVector([self._sigma(context)])


class CupLocalizer(LeafSystem):
    """A Kalman filter (filterpy) over the static cup's (x, y), updated periodically.

    .. pydrake_system::
        name: CupLocalizer
        input_ports:
        - observation
        - observation_sigma
        output_ports:
        - cup_mean
        - cup_covariance

    All in the **table-top frame**: ``observation`` (2) and ``cup_mean`` (2) are (x, y)
    there, ``observation_sigma`` (1) metres, ``cup_covariance`` (4) a row-major 2x2, m^2.

    Args:
        prior_mean, prior_cov: the belief before any observation.
        period: seconds between observations.
    """

    def __init__(self, prior_mean=(0.0, 0.0), prior_cov=((0.25, 0.0), (0.0, 0.25)), period: float = 0.1):
        super().__init__()
        self.set_name("cup_localizer")  # a readable default name, as Drake's own systems have
        self._obs = self.DeclareVectorInputPort("observation", 2)
        self._sigma = self.DeclareVectorInputPort("observation_sigma", 1)
        self._kf = self.DeclareAbstractState(AbstractValue.Make(make_filter(prior_mean, prior_cov)))
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, period, self._Update)
        self.DeclareVectorOutputPort(
            "cup_mean", 2, self._CalcMean, prerequisites_of_calc={self.abstract_state_ticket(self._kf)}
        )
        self.DeclareVectorOutputPort(
            "cup_covariance", 4, self._CalcCovariance, prerequisites_of_calc={self.abstract_state_ticket(self._kf)}
        )

    def _Update(self, context, state) -> None:
        kf = context.get_abstract_state(self._kf).get_value()
        # observe() returns an updated copy: the filter in the context is never changed in place.
        state.get_mutable_abstract_state(self._kf).set_value(
            observe(kf, self._obs.Eval(context), float(self._sigma.Eval(context)[0]))
        )

    def _CalcMean(self, context, output: BasicVector) -> None:
        output.SetFromVector(context.get_abstract_state(self._kf).get_value().x.reshape(2))

    def _CalcCovariance(self, context, output: BasicVector) -> None:
        output.SetFromVector(context.get_abstract_state(self._kf).get_value().P.reshape(4))
