"""Capability map: construction, queries, oracles, persistence, resumable builds."""

import dataclasses
import json
import math
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from arplace_drake import capability_map as dut
from arplace_drake import kinematics as K
from arplace_drake.capability_map import builder as build_module
from arplace_drake.errors import ConfigError

SMALL = dut.CapabilityMapConfig(voxel_size=0.1, n_points=50, n_rolls=8)


@pytest.fixture(scope="module")
def default_map():
    return dut.build()


@pytest.fixture(scope="module")
def small_map():
    return dut.build(SMALL)


def test_spiral_points_are_unit_and_even():
    n = dut.sphere_points(200)
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    # Even spread: the mean is the centre and nearest-neighbour distances vary little.
    assert np.linalg.norm(n.mean(axis=0)) < 1e-2
    d = np.linalg.norm(n[:, None] - n[None], axis=2) + np.eye(200) * 9
    nn = d.min(axis=1)
    assert nn.std() / nn.mean() < 0.1


def test_frames_point_their_z_axis_at_the_sphere_centre(small_map):
    L = small_map._layout
    idx = np.array([5, 1234])
    X = L.frames(idx)
    c = L.centres(idx)
    for v in range(2):
        to_centre = c[v] - X[v, ..., :3, 3]
        np.testing.assert_allclose(np.linalg.norm(to_centre, axis=-1), L.radius)
        np.testing.assert_allclose(X[v, ..., :3, 2], to_centre / L.radius, atol=1e-12)
        # Rolls are rotations about z, equally spaced.
        x0, x1 = X[v, 0, 0, :3, 0], X[v, 0, 1, :3, 0]
        assert math.acos(np.clip(x0 @ x1, -1, 1)) == pytest.approx(2 * math.pi / SMALL.n_rolls)


def test_analytic_bits_equal_closed_form_ik_of_every_frame(default_map):
    """The structured build (solve per point, rolls by q6) against IK of each frame."""
    L = default_map._layout
    rng = np.random.default_rng(0)
    idx = rng.choice(np.flatnonzero(default_map.reachability_index > 0), 40, replace=False)
    X = L.frames(idx)
    ref = K.inverse_kinematics(X.reshape(-1, 4, 4))[1].any(axis=1).reshape(X.shape[:3])
    np.testing.assert_array_equal(default_map._bits()[idx], ref)


def test_reachability_index_is_share_of_points_with_a_reachable_frame(small_map):
    bits = small_map._bits()
    v = int(np.argmax(small_map.reachability_index))
    assert small_map.reachability_index[v] == pytest.approx(100.0 * np.mean(bits[v].any(axis=1)))
    assert 0.0 < small_map.reachability_index.max() <= 100.0


def test_nearest_query_on_the_map_frames_returns_their_bits(small_map):
    L = small_map._layout
    idx = np.flatnonzero(small_map.reachability_index > 0)[:60]
    X = L.frames(idx)
    np.testing.assert_array_equal(
        small_map.is_reachable(X.reshape(-1, 4, 4), interpolate=False), small_map._bits()[idx].reshape(-1)
    )


def _reference_interpolated(cmap, X):
    """Slow numpy reference of the interpolated pose query, written from its docstring."""
    from scipy.spatial import cKDTree

    L = cmap._layout
    bits = cmap._bits()
    z, x = X[:, :3, 2], X[:, :3, 0]
    c = X[:, :3, 3] + L.radius * z
    g = (c - L.lower) / L.config.voxel_size - 0.5
    i0 = np.floor(g).astype(int)
    f = g - i0
    normals = L.normals
    R = dut.point_frames(normals)
    dist, pts = cKDTree(normals).query(-z, k=4)
    K_ = cmap.config.n_rolls
    out = np.zeros(len(X), bool)
    for q in range(len(X)):
        w_dir = 1.0 / (np.linalg.norm(normals[pts[q]] + z[q], axis=1) + 1e-3)
        value = 0.0
        for j, p in enumerate(pts[q]):
            u = math.atan2(x[q] @ R[p, :, 1], x[q] @ R[p, :, 0]) * K_ / (2 * math.pi)
            k0 = math.floor(u)
            fr = u - k0
            acc = 0.0
            for a in (0, 1):
                for b in (0, 1):
                    for cc in (0, 1):
                        ijk = i0[q] + (a, b, cc)
                        if np.any(ijk < 0) or np.any(ijk >= L.n_side):
                            continue
                        w = (
                            (f[q, 0] if a else 1 - f[q, 0])
                            * (f[q, 1] if b else 1 - f[q, 1])
                            * (f[q, 2] if cc else 1 - f[q, 2])
                        )
                        v = (ijk[0] * L.n_side + ijk[1]) * L.n_side + ijk[2]
                        acc += w * ((1 - fr) * bits[v, p, k0 % K_] + fr * bits[v, p, (k0 + 1) % K_])
            value += w_dir[j] * acc
        out[q] = value >= 0.5 * w_dir.sum()
    return out


def test_interpolated_kernel_matches_numpy_reference(default_map):
    rng = np.random.default_rng(3)
    X = dut.random_workspace_poses(3000, 0.75, rng)
    fast = default_map.is_reachable(X)
    slow = _reference_interpolated(default_map, X)
    # The lookup table of nearest points can swap two nearly equidistant points.
    assert np.mean(fast == slow) >= 0.998


def test_pose_query_agrees_with_exact_ik_at_5cm(default_map):
    rng = np.random.default_rng(11)
    X = dut.random_workspace_poses(100_000, K.POWERCUBE_ARM.reach, rng)
    exact = K.inverse_kinematics(X)[1].any(axis=1)
    assert np.mean(default_map.is_reachable(X) == exact) >= 0.97
    # The nearest-frame lookup is coarser (measured 95 %).
    assert np.mean(default_map.is_reachable(X, interpolate=False) == exact) >= 0.93


def test_position_query(default_map):
    # The shoulder's reach is 0.70 m: a position at 1 m is outside, one at 0.4 m in front inside.
    assert not default_map.is_position_reachable(np.array([1.0, 0.0, 0.0]))[0]
    assert default_map.is_position_reachable(np.array([0.4, 0.0, 0.0]))[0]
    # Outside the cube is never reachable.
    assert not default_map.is_position_reachable(np.array([[5.0, 5.0, 5.0]]))[0]
    # Positions the closed form reaches lie in voxels with a reachable sphere point (an
    # upper bound, up to positions less than a sphere radius from their voxel's sphere).
    rng = np.random.default_rng(1)
    q = rng.uniform(K.POWERCUBE_ARM.lower, K.POWERCUBE_ARM.upper, (20000, 6))
    p = K.forward_kinematics(q)[:, :3, 3]
    assert np.mean(default_map.is_position_reachable(p)) >= 0.995


def test_base_placements_transform_chain_matches_drake(default_map, scenario):
    """The inverse query's X_AT equals the one Drake's plant gives for the same base pose."""
    from pydrake.math import RigidTransform

    from arplace_drake import scene
    from arplace_drake.grasp import SideGrasp

    _, models = scene.MakeSceneDiagram(scenario)
    plant = models.plant
    ctx = plant.CreateDefaultContext()
    X_WO = plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName("cup", models.cup)).GetAsMatrix4()  # Drake's
    X_OT = SideGrasp().X_OT()
    grid = default_map.base_placements(X_WO, models.robot.arm("right").X_BA, X_OT)
    xy = grid.centres().reshape(-1, 2)
    rng = np.random.default_rng(5)
    pick = np.concatenate(
        [
            rng.choice(np.flatnonzero(grid.values.reshape(-1) > 0), 20),
            rng.choice(np.flatnonzero(grid.values.reshape(-1) == 0), 20),
        ]
    )
    A = plant.GetFrameByName("right_arm_mount")
    for i in pick:
        d = X_WO[:2, 3] - xy[i]
        q = models.robot_positions(base=(xy[i, 0], xy[i, 1], math.atan2(d[1], d[0])))
        plant.SetPositions(ctx, q)
        X_WA = plant.CalcRelativeTransform(ctx, plant.world_frame(), A)
        X_AT = [(X_WA.inverse() @ RigidTransform(X_WO @ X)).GetAsMatrix4() for X in X_OT]
        assert grid.values.reshape(-1)[i] == float(default_map.is_reachable(np.array(X_AT)).any())
    assert 0.02 < grid.values.mean() < 0.5


def test_save_load_round_trip_and_atomic_write(small_map, tmp_path):
    path = tmp_path / "m.npz"
    small_map.save(path)
    assert [p.name for p in tmp_path.iterdir()] == ["m.npz"]  # no temporary left
    m = dut.CapabilityMap.load(path)
    np.testing.assert_array_equal(m.reachability_index, small_map.reachability_index)
    X = dut.random_workspace_poses(2000, 0.7, np.random.default_rng(0))
    np.testing.assert_array_equal(m.is_reachable(X), small_map.is_reachable(X))
    assert m.info()["hash"] == small_map.hash


@pytest.mark.parametrize("damage", ["truncate", "random", "empty"])
def test_damaged_map_file_is_refused(small_map, tmp_path, damage):
    path = tmp_path / "m.npz"
    small_map.save(path)
    data = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "random":
        path.write_bytes(np.random.default_rng(0).bytes(len(data)))
    else:
        path.write_bytes(b"")
    with pytest.raises(dut.CapabilityMapError, match="not a readable capability map"):
        dut.CapabilityMap.load(path)


def test_map_for_another_model_is_refused(small_map, tmp_path, monkeypatch):
    path = tmp_path / "m.npz"
    small_map.save(path)
    monkeypatch.setattr(dut.map, "map_hash", lambda config, trusted: "0" * 64)  # as if the model changed
    with pytest.raises(dut.CapabilityMapError, match="built for another arm model"):
        dut.CapabilityMap.load(path)
    assert dut.CapabilityMap.load(path, check_hash=False).hash == small_map.hash


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("voxel_size", 0.0, "voxel_size must be from 0.005"),
        ("voxel_size", -0.05, "voxel_size must be from 0.005"),
        ("n_points", 0, "n_points must be from 1"),
        ("n_rolls", 17, "n_rolls must be from 1 to 16"),  # refused before the build, not after it
        ("extent", 50.0, "extent must be"),
        ("backend", "magic", "backend must be"),
        ("voxel_size", float("nan"), "finite"),
    ],
)
def test_bad_config_is_refused(field, value, match):
    with pytest.raises(ConfigError, match=match):
        dut.build(dataclasses.replace(SMALL, **{field: value}))


def test_arm_model_without_the_named_frames_is_refused():
    from arplace_drake.packages import ModelError

    with pytest.raises(ModelError, match="no frame named 'wrist_tcp'"):
        dut.DrakeIk(dataclasses.replace(SMALL, backend="drake", tcp_frame="wrist_tcp"))


def test_build_resumes_from_finished_chunks(tmp_path, monkeypatch, small_map):
    calls = {"n": 0}
    real = build_module.analytic_bits

    def crashing(layout, idx):
        calls["n"] += 1
        if calls["n"] == 6:
            raise KeyboardInterrupt  # the build dies mid-way
        return real(layout, idx)

    monkeypatch.setattr(build_module, "analytic_bits", crashing)
    with pytest.raises(KeyboardInterrupt):
        dut.build(SMALL, workdir=tmp_path / "w", chunk_voxels=200)
    finished = len(list((tmp_path / "w").glob("chunk_*.npz")))
    assert finished >= 5
    calls["n"] = 100
    m = dut.build(SMALL, workdir=tmp_path / "w", chunk_voxels=200)
    np.testing.assert_array_equal(m._bits(), small_map._bits())


def test_build_killed_with_sigkill_resumes_to_the_same_map(tmp_path, small_map):
    out = tmp_path / "m.npz"
    code = (
        "import sys; from arplace_drake import capability_map as cm\n"
        "if __name__ == '__main__':\n"
        f"    cm.build_or_load({str(out)!r}, cm.CapabilityMapConfig(voxel_size=0.1, n_points=50, n_rolls=8),\n"
        "                     chunk_voxels=2)\n"
    )
    # Tiny chunks (each written with fsync) make the build slow enough to kill part way.
    proc = subprocess.Popen([sys.executable, "-c", code])
    work = pathlib.Path(str(out) + ".partial")
    deadline = time.time() + 60
    while time.time() < deadline and len(list(work.glob("chunk_*.npz"))) < 10:
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not out.exists()
    assert len(list(work.glob("chunk_*.npz"))) >= 10
    m = dut.build_or_load(out, SMALL)
    np.testing.assert_array_equal(m._bits(), small_map._bits())
    assert not work.exists()


def test_drake_backend_agrees_with_closed_form(default_map):
    """The drake backend on runs of voxels across the workspace, one worker."""
    config = dataclasses.replace(dut.CapabilityMapConfig(), backend="drake")
    L = default_map._layout
    n = L.n_side
    idx = np.array([(13 * n + 15) * n + k for k in range(14, 16)])  # near the shoulder
    bits = dut.drake_chunk(dataclasses.asdict(config), idx, 0)
    ref = default_map._bits()[idx]
    assert bits.size >= 2000
    assert np.mean(bits == ref) >= 0.98
    assert ref.mean() > 0.2  # a region with reachable and unreachable frames


def test_reach_bound_of_the_chain_is_the_link_lengths():
    ik = dut.DrakeIk(dataclasses.replace(SMALL, backend="drake"))
    assert ik.reach_bound == pytest.approx(K.POWERCUBE_ARM.reach)


def test_oracle_validation_reports_a_consistent_confusion_matrix(default_map):
    r = dut.compare_with_ik_oracle(default_map, n_samples=100, restarts=20, seed=2, workers=1)
    for q in ("pose", "position"):
        c = r[q]
        assert c["tp"] + c["tn"] + c["fp"] + c["fn"] == 100
        assert c["agreement"] >= 0.9


def test_cli_info_validate_show_and_errors(small_map, tmp_path):
    path = tmp_path / "m.npz"
    small_map.save(path)
    exe = [sys.executable, "-m", "arplace_drake.cli"]
    info = json.loads(
        subprocess.run(exe + ["capmap", "info", str(path), "--json"], check=True, capture_output=True, text=True).stdout
    )
    assert {"voxels", "d_max", "build_seconds"} <= set(info)
    assert info["voxels"] == small_map.info()["voxels"]
    val = json.loads(
        subprocess.run(
            exe + ["capmap", "validate", str(path), "--samples", "40", "--json"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    )
    assert {"agreement", "tp", "tn", "fp", "fn"} <= set(val)
    subprocess.run(exe + ["capmap", "show", str(path), "--out-dir", str(tmp_path)], check=True, capture_output=True)
    for name in ("capmap_spheres.html", "fig6_capability_slices.png", "fig7_base_placements.png"):
        assert (tmp_path / name).stat().st_size > 1000
    path.write_bytes(path.read_bytes()[:100])
    r = subprocess.run(exe + ["capmap", "info", str(path)], capture_output=True, text=True)
    assert r.returncode == 2
    assert r.stderr.startswith("arplace: error:") and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
