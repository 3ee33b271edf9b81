"""Cup localisation: the Kalman filter against its closed form, and the Drake systems."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from arplace_drake import localization as dut
from arplace_drake.errors import ConfigError
from arplace_drake.systems import CupCamera, CupLocalizer


def test_posterior_of_repeated_observations_matches_closed_form():
    P0 = np.diag([0.04, 0.01])
    kf = dut.make_filter([0.0, 0.0], P0)
    z, sigma, n = np.array([0.1, -0.05]), 0.02, 7
    for _ in range(n):
        kf = dut.observe(kf, z, sigma)
    P = np.linalg.inv(np.linalg.inv(P0) + n * np.eye(2) / sigma**2)
    np.testing.assert_allclose(kf.P, P, rtol=1e-9)
    np.testing.assert_allclose(kf.x.ravel(), P @ (n * z / sigma**2), rtol=1e-9)


def test_observe_does_not_change_its_input():
    kf = dut.make_filter([0.0, 0.0], np.eye(2) * 0.01)
    dut.observe(kf, [1.0, 1.0], 0.01)
    assert kf.x.ravel().tolist() == [0.0, 0.0]


def test_noise_grows_with_distance():
    cam = dut.CameraConfig()
    assert dut.observation_sigma(cam, 2.0) > dut.observation_sigma(cam, 0.5) > 0


@pytest.mark.parametrize("cov", [[[1, 0], [0, -1]], [[1, 2], [0, 1]], [[np.nan, 0], [0, 1]], [1, 2, 3]])
def test_bad_covariances_are_refused(cov):
    with pytest.raises(ConfigError):
        dut.check_covariance(cov)


def test_localizer_system_equals_the_filter_functions():
    b = DiagramBuilder()
    cam = b.AddSystem(CupCamera())
    loc = b.AddSystem(CupLocalizer(prior_mean=(0.1, -0.1), prior_cov=((0.04, 0), (0, 0.04)), period=0.1))
    b.Connect(b.AddSystem(ConstantVectorSource([0.0, -0.2])).get_output_port(), cam.GetInputPort("true_cup"))
    b.Connect(
        b.AddSystem(ConstantVectorSource([0.0, -1.0, 1.2])).get_output_port(), cam.GetInputPort("camera_position")
    )
    b.Connect(b.AddSystem(ConstantVectorSource([0.5, -1.0])).get_output_port(), cam.GetInputPort("noise"))
    b.Connect(cam.GetOutputPort("observation"), loc.GetInputPort("observation"))
    b.Connect(cam.GetOutputPort("observation_sigma"), loc.GetInputPort("observation_sigma"))
    diagram = b.Build()
    sim = Simulator(diagram)
    sim.AdvanceTo(1.05)  # updates at 0.1, 0.2, ..., 1.0
    ctx = loc.GetMyContextFromRoot(sim.get_context())
    sigma = dut.observation_sigma(dut.CameraConfig(), np.linalg.norm([0.0, 0.8, -0.4]))
    kf = dut.make_filter([0.1, -0.1], np.eye(2) * 0.04)
    for _ in range(10):
        kf = dut.observe(kf, np.array([0.0, -0.2]) + sigma * np.array([0.5, -1.0]), sigma)
    np.testing.assert_allclose(loc.GetOutputPort("cup_mean").Eval(ctx), kf.x.ravel(), rtol=1e-9)
    np.testing.assert_allclose(loc.GetOutputPort("cup_covariance").Eval(ctx), kf.P.ravel(), rtol=1e-9)
