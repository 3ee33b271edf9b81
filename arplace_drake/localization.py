"""Cup localisation: a simulated camera whose noise grows with distance, and a Kalman filter.

The cup is static, so the filter's state is its (x, y) position in the table-top frame with
an identity transition and no process noise; each observation is the position plus
Gaussian noise of standard deviation ``sigma0 + sigma_per_m * distance`` per axis.
"""

import dataclasses

import numpy as np

from arplace_drake.errors import ConfigError


@dataclasses.dataclass
class CameraConfig:
    """The head camera's cup detector."""

    # Noise at zero distance, metres (per axis, one standard deviation).
    sigma0: float = 0.002
    # Growth of the noise with distance from the camera to the cup, metres per metre.
    sigma_per_m: float = 0.01
    # Observations taken on arrival at the base goal, before reaching.
    arrival_observations: int = 20


def observation_sigma(camera: CameraConfig, distance: float) -> float:
    """Standard deviation of one observation at a distance, metres."""
    return camera.sigma0 + camera.sigma_per_m * float(distance)


def check_covariance(cov, what: str = "cup covariance") -> np.ndarray:
    """A 2x2 symmetric positive semi-definite matrix, or a ConfigError naming the problem."""
    c = np.asarray(cov, float)
    if c.shape == (4,):
        c = c.reshape(2, 2)
    if c.shape != (2, 2):
        raise ConfigError(f"{what} must be 2x2, not of shape {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ConfigError(f"{what} has non-finite entries: {c.tolist()}")
    if not np.allclose(c, c.T, atol=1e-12):
        raise ConfigError(f"{what} is not symmetric: {c.tolist()}")
    if np.linalg.eigvalsh(c).min() < -1e-12:
        raise ConfigError(
            f"{what} is not positive semi-definite (eigenvalues {np.round(np.linalg.eigvalsh(c), 6).tolist()})"
        )
    return c


def make_filter(mean, cov):
    """A filterpy KalmanFilter for a static cup, starting from a belief."""
    from filterpy.kalman import KalmanFilter

    kf = KalmanFilter(dim_x=2, dim_z=2)
    kf.x = np.asarray(mean, float).reshape(2, 1).copy()
    # A zero prior covariance would make the filter ignore every observation; a belief of
    # "exactly known" is kept as a tiny one.
    kf.P = check_covariance(cov) + 1e-12 * np.eye(2)
    kf.F = np.eye(2)
    kf.H = np.eye(2)
    kf.Q = np.zeros((2, 2))
    return kf


def observe(kf, z, sigma: float):
    """A copy of the filter updated with observation z of standard deviation sigma."""
    import copy

    kf = copy.deepcopy(kf)
    kf.predict()
    kf.update(np.asarray(z, float).reshape(2, 1), R=np.eye(2) * sigma**2)
    return kf


def estimate_on_arrival(mean, cov, true_xy, distance: float, camera: CameraConfig, rng: np.random.Generator):
    """The belief after the arrival observations of the true cup from a distance.

    Returns:
        (mean (2,), covariance (2, 2)).
    """
    kf = make_filter(mean, cov)
    sigma = observation_sigma(camera, distance)
    R = np.eye(2) * sigma**2
    for _ in range(camera.arrival_observations):
        # observe()'s steps on this local filter, without its copy (which took most of a trial's time).
        kf.predict()
        kf.update((np.asarray(true_xy) + rng.normal(0.0, sigma, 2)).reshape(2, 1), R=R)
    return kf.x.reshape(2).copy(), kf.P.copy()
