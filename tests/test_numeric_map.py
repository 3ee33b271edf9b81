"""The numeric capability-map backend, for any arm: against the closed form, Drake IK and the CLI."""

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from arplace_drake import capability_map as cm
from arplace_drake.capability_map import numeric as nm
from arplace_drake.robot import load_robot

PANDA = {
    "backend": "numeric",
    "arm_model": "package://arplace/panda_arm.urdf",
    "mount_frame": "panda_link0",
    "tcp_frame": "panda_tcp",
    "arm_joints": [f"panda_joint{i}" for i in range(1, 8)],
}
EXE = [sys.executable, "-m", "arplace_drake.cli"]


@pytest.fixture(scope="module")
def default_map():
    return cm.build()


def test_numeric_bits_equal_the_closed_form_on_the_powercube(default_map):
    """Runs of voxels across the workspace of the arm that has a closed form: the two backends agree."""
    config = dataclasses.replace(cm.CapabilityMapConfig(), backend="numeric")
    L = default_map._layout
    n = L.n_side
    idx = np.concatenate(
        [
            [(i * n + j) * n + k for k in range(kk, kk + 3)]
            for i, j, kk in ((13, 15, 14), (10, 12, 12), (16, 14, 9), (14, 9, 17))
        ]
    )
    bits = nm.numeric_bits(config, cm.Layout(config, L.extent), idx)
    ref = default_map._bits()[idx]
    assert 0.2 < ref.mean() < 0.8  # reachable and unreachable frames both
    assert np.mean(bits == ref) >= 0.995
    # False positives are frames within the solvers' tolerance (0.5 mm, 5 mrad; Drake's 0.2 mm) of
    # a reachable one, at the joint limits' boundary, where the closed form is exact: about 0.5 %.
    assert np.sum(bits & ~ref) <= 0.01 * np.sum(~ref)


def test_numeric_reach_bound_is_tight_and_sampled():
    """The box comes from forward-kinematics samples, not the summed link lengths."""
    config = cm.CapabilityMapConfig(**PANDA)
    ik = nm.numeric_ik(config)
    reach = nm.reach_of_samples(ik)
    links = cm.DrakeIk(dataclasses.replace(config, backend="drake")).reach_bound
    assert 1.2 < reach < links - 0.03
    assert cm.arm_reach(config) == pytest.approx(reach + config.numeric_margin)


def _panda_voxels(p):
    """The Panda's coarse map (10 cm, 30 points, 4 rolls), its IK and layout, the voxel at p and its z neighbours."""
    config = cm.CapabilityMapConfig(**PANDA, voxel_size=0.1, n_points=30, n_rolls=4)
    ik = nm.numeric_ik(config)
    L = cm.Layout(config, cm.resolve_extent(config, nm.reach_of_samples(ik) + config.numeric_margin))
    n = L.n_side
    i, j, k = np.floor((np.array(p) + L.extent) / config.voxel_size).astype(int)
    return config, ik, L, np.array([(i * n + j) * n + k + d for d in (-1, 0, 1)])


def test_numeric_bits_of_the_panda_agree_with_a_drake_ik_oracle():
    """A run of voxels towards the edge of the Panda's reach: every frame against Drake IK from 10 random starts."""
    from arplace_drake.capability_map.oracle import oracle_chunk

    config, ik, L, idx = _panda_voxels([0.8, 0.0, 0.4])
    mine = nm.numeric_bits(config, L, idx).reshape(-1)
    truth, _ = oracle_chunk(
        dataclasses.asdict(dataclasses.replace(config, backend="drake")), L.frames(idx).reshape(-1, 4, 4), 10, 0
    )
    assert 0.1 < truth.mean() < 0.9  # reachable and unreachable frames both
    assert np.mean(mine == truth) >= 0.97
    assert np.sum(mine & ~truth) <= 0.02 * np.sum(~truth)


def test_the_prune_skips_points_far_from_every_sample_and_keeps_the_map():
    """numeric_prune leaves unsolved only points no sample comes near: the Panda's bits with and without it."""
    # Voxels 0.9 m out, near the edge of the reach, so that some points are far from every sample.
    config, ik, L, idx = _panda_voxels([0.9, 0.0, 0.4])
    targets = L.frames(idx)[:, :, 0].reshape(-1, 4, 4)
    far = ik.nearest_samples(targets, 1)[1] > config.numeric_prune
    assert 0.1 < far.mean() < 0.9  # the prune has something to skip here, and something to keep
    pruned = nm.numeric_bits(config, L, idx)
    full = nm.numeric_bits(dataclasses.replace(config, numeric_prune=0.0), L, idx)
    assert full.any() and np.array_equal(pruned, full)


def test_config_for_a_robot_arm_names_its_model_and_frames():
    config = cm.config_for_arm(load_robot("ridgeback_panda"))
    assert (config.backend, config.arm_model, config.mount_frame, config.tcp_frame) == (
        "numeric",
        "package://arplace/panda_arm.urdf",
        "panda_link0",
        "panda_tcp",
    )
    assert cm.config_for_arm(load_robot("b21")) == cm.CapabilityMapConfig()  # the closed form's map
    assert cm.map_hash(cm.config_for_arm(load_robot("b21"))) == cm.map_hash(cm.CapabilityMapConfig())


@pytest.mark.parametrize("route", ["config", "flags", "robot"])
def test_cli_builds_a_map_of_another_arm_by_every_route(tmp_path, route):
    """--config YAML, --arm-model and frames, and --robot all give the same map of the Panda arm."""
    small = ["--voxel-size", "0.25", "--points", "6", "--rolls", "2"]
    out = tmp_path / "m.npz"
    if route == "config":
        (tmp_path / "arm.yaml").write_text("\n".join(f"{k}: {json.dumps(v)}" for k, v in PANDA.items()) + "\n")
        args = ["--config", str(tmp_path / "arm.yaml")]
    elif route == "flags":
        args = [
            "--arm-model",
            PANDA["arm_model"],
            "--mount-frame",
            "panda_link0",
            "--tcp-frame",
            "panda_tcp",
            "--joints",
            *PANDA["arm_joints"],
        ]
    else:
        args = ["--robot", "ridgeback_panda"]
    p = subprocess.run(
        EXE + ["capmap", "build", *args, *small, "--out", str(out), "--workers", "1", "--json"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    info = json.loads(p.stdout)
    assert info["voxels_reachable"] > 0
    m = cm.CapabilityMap.load(out)
    assert m.config.arm_model == PANDA["arm_model"] and m.config.backend == "numeric"
    assert m.hash == cm.map_hash(cm.CapabilityMapConfig(**PANDA, voxel_size=0.25, n_points=6, n_rolls=2))


def test_cli_refuses_the_closed_form_for_another_arm(tmp_path):
    p = subprocess.run(
        EXE
        + [
            "capmap",
            "build",
            "--arm-model",
            PANDA["arm_model"],
            "--mount-frame",
            "panda_link0",
            "--tcp-frame",
            "panda_tcp",
            "--backend",
            "analytic",
            "--out",
            str(tmp_path / "m.npz"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 2 and "needs --backend numeric or drake" in p.stderr
    assert not (tmp_path / "m.npz").exists()
