"""The bad inputs of the third reliability round (issue 26): robot descriptions from someone
else, episodes, PDMs and the cache. One test per case; each failed before its fix.

Every robot here is a copy of the second robot (ridgeback_panda) in a temporary folder, with
its model files next to its description, changed in one place. No test writes outside its
temporary folder.
"""

import json
import os
import pathlib
import re
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
from support import make_robot, quick, rewrite_npz

from arplace_drake import cli, files
from arplace_drake.errors import ConfigError
from arplace_drake.learning.pdm import PdmError, PointDistributionModel
from arplace_drake.packages import models_dir
from arplace_drake.robot import load_robot
from arplace_drake.trials import TrialSpec, TrialStore, run_trials

PY = sys.executable
SECRET = "root:x:0:0:this-must-never-reach-a-page"
# A one-triangle glTF whose buffer is a file named by URI; its bytes form the triangle.
TRIANGLE = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0]], np.float32).tobytes()


def gltf(uri: str) -> str:
    return json.dumps(
        {
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "accessors": [
                {
                    "bufferView": 0,
                    "componentType": 5126,
                    "count": 3,
                    "type": "VEC3",
                    "min": [0, 0, 0],
                    "max": [0.1, 0.1, 0],
                }
            ],
            "bufferViews": [{"buffer": 0, "byteLength": 36}],
            "buffers": [{"uri": uri, "byteLength": 36}],
        }
    )


def run_cli(*argv, cwd=None, timeout=240, env=None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [PY, "-m", "arplace_drake.cli", *map(str, argv)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        env={**os.environ, **(env or {})},
    )


@pytest.fixture(scope="module")
def secret(tmp_path_factory) -> pathlib.Path:
    """A file outside every robot's folder, standing for /etc/passwd (whose bytes must not leak)."""
    path = tmp_path_factory.mktemp("elsewhere") / "secret.bin"
    path.write_text(SECRET)
    return path


# 1. A robot's model files cannot pull another file into the "self-contained" pages.


def test_a_valid_mesh_robot_loads_and_draws(tmp_path):
    """The rule refuses only what leaves the robot's folders: meshes, materials and buffers inside it load."""
    (tmp_path / "r" / "meshes").mkdir(parents=True)
    # A material library that is missing (as third-party OBJs name) is nothing to read: no error.
    (tmp_path / "r" / "meshes" / "deck.obj").write_text(
        "mtllib deck.mtl absent.obj.mtl\n"
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\n"
        "usemtl m\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
    )
    (tmp_path / "r" / "meshes" / "deck.mtl").write_text("newmtl m\nKd 0.2 0.3 0.4\n")
    (tmp_path / "r" / "meshes" / "tri.bin").write_bytes(TRIANGLE)
    (tmp_path / "r" / "meshes" / "tri.gltf").write_text(gltf("tri.bin"))
    desc = make_robot(tmp_path / "r", mesh="meshes/deck.obj")
    urdf = (
        (tmp_path / "r" / "ridgeback.urdf")
        .read_text()
        .replace(
            '<link name="base">',
            '<link name="base">\n<visual><geometry><mesh filename="meshes/tri.gltf"/></geometry></visual>',
            1,
        )
    )
    (tmp_path / "r" / "ridgeback.urdf").write_text(urdf)
    files_read = load_robot(desc).description.model_file(0)
    assert files_read == (tmp_path / "r" / "ridgeback.urdf").resolve()
    p = run_cli("scene", "--robot", desc, "--html", tmp_path / "scene.html")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "scene.html").stat().st_size > 100_000


def test_a_recording_of_a_robot_with_obj_and_mtl_visuals_moves_every_link(tmp_path):
    """OBJ meshes with their MTL on the base and on every arm link: each link's track in the page moves."""
    from support import recorded_commands

    r = tmp_path / "r"
    (r / "meshes").mkdir(parents=True)
    (r / "meshes" / "part.obj").write_text(
        "mtllib part.mtl\nv 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nusemtl m\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
    )
    (r / "meshes" / "part.mtl").write_text("newmtl m\nKd 0.8 0.3 0.2\n")
    desc = make_robot(r, mesh="meshes/part.obj")
    arm = (r / "panda_arm.urdf").read_text()
    visual = '<visual><geometry><mesh filename="meshes/part.obj"/></geometry></visual>'
    arm = re.sub(r'(<link name="panda_link[1-7]">)', r"\1" + visual, arm)
    assert arm.count("part.obj") == 7
    (r / "panda_arm.urdf").write_text(arm)
    p = run_cli("trial", "--robot", desc, "--goal", "0.05", "-0.95", "--show", tmp_path / "trial.html")
    assert p.returncode == 0 and "success" in p.stdout, p.stdout + p.stderr
    commands = recorded_commands((tmp_path / "trial.html").read_text())
    meshes = {c["path"].rsplit("/", 2)[0] for c in commands if c.get("type") == "set_object" and "/Mesh" in c["path"]}
    assert {f"/drake/visualizer/panda/panda_link{k}" for k in range(1, 8)} | {
        "/drake/visualizer/ridgeback/base"
    } <= meshes
    (animation,) = [c for c in commands if c.get("type") == "set_animation"]
    spread = {}
    for clip in animation["animations"]:
        for track in clip["clip"]["tracks"]:
            values = np.array([k["value"] for k in track["keys"]], float)
            spread[(clip["path"], track["name"])] = float(np.ptp(values, axis=0).max())
    for link in meshes:
        assert spread[(link, ".position")] > 0.1, link  # the base drives; the arm links ride along and reach
    for k in range(2, 8):
        assert spread[(f"/drake/visualizer/panda/panda_link{k}", ".quaternion")] > 0.1, k  # the arm moves itself
    assert spread[("/drake/visualizer/table/table", ".position")] == 0.0


@pytest.mark.parametrize(
    "case", ["gltf_absolute", "gltf_relative", "obj_absolute", "obj_outside", "package_escape", "mtl_texture"]
)
def test_a_mesh_naming_a_file_outside_the_robot_is_refused_before_drake_reads_it(tmp_path, secret, case):
    r = tmp_path / "robots" / "r"
    (r / "meshes").mkdir(parents=True)
    (r / "meshes" / "ok.obj").write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n")
    outside = tmp_path / "robots" / "stolen.obj"
    outside.write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n")
    rel = os.path.relpath(secret, r / "meshes")
    mesh, element = {
        "gltf_absolute": ("meshes/evil.gltf", "buffers[0].uri"),
        "gltf_relative": ("meshes/evil.gltf", "buffers[0].uri"),
        "obj_absolute": (str(outside), "<mesh filename>"),
        "obj_outside": ("../stolen.obj", "<mesh filename>"),
        "package_escape": ("package://arplace/../../../../../../../.." + str(secret), "<mesh filename>"),
        "mtl_texture": ("meshes/tex.obj", "map_Kd"),
    }[case]
    (r / "meshes" / "evil.gltf").write_text(gltf(str(secret) if case == "gltf_absolute" else rel))
    (r / "meshes" / "tex.obj").write_text("mtllib tex.mtl\nv 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n")
    (r / "meshes" / "tex.mtl").write_text(f"newmtl m\nmap_Kd {secret}\n")
    desc = make_robot(r, mesh=mesh)
    p = run_cli("scene", "--robot", desc, "--html", tmp_path / "scene.html")
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("arplace: error: ")
    assert str(desc) in lines[0] and element in lines[0]
    assert "leaves its package" in lines[0] or "outside the folders" in lines[0]
    assert not (tmp_path / "scene.html").exists()
    assert SECRET not in p.stdout + p.stderr


@pytest.mark.parametrize(
    "url, match",
    [
        ("/etc/passwd", "outside the folders"),
        ("file:///etc/passwd", "outside the folders"),
        ("package://arplace/../../../../etc/passwd", "leaves its package"),
        ("http://example.com/r.urdf", "only package"),
    ],
)
def test_a_model_url_out_of_the_robots_folders_is_refused(tmp_path, url, match):
    desc = make_robot(tmp_path / "r", yaml_edit=lambda t: t.replace("file: ridgeback.urdf", f"file: '{url}'"))
    with pytest.raises(ConfigError, match=match) as e:
        load_robot(desc)
    assert str(desc) in str(e.value) and "directives: add_model ridgeback: file" in str(e.value)


def test_a_package_declared_by_the_description_may_hold_the_models(tmp_path):
    """A user's own folder elsewhere works once it is named under packages:."""
    pkg = tmp_path / "shared_models"
    pkg.mkdir()
    shutil.copy(models_dir() / "panda_arm.urdf", pkg / "panda_arm.urdf")
    desc = make_robot(
        tmp_path / "r",
        yaml_edit=lambda t: (
            t.replace("file: panda_arm.urdf", "file: package://mine/panda_arm.urdf") + f"packages: {{mine: {pkg}}}\n"
        ),
    )
    assert load_robot(desc).description.model_file(1) == (pkg / "panda_arm.urdf").resolve()
    undeclared = make_robot(
        tmp_path / "r2", yaml_edit=lambda t: t.replace("file: panda_arm.urdf", "file: package://mine/panda_arm.urdf")
    )
    with pytest.raises(ConfigError, match="package 'mine', which is not known"):
        load_robot(undeclared)


def test_a_model_by_absolute_path_loads_once_its_folder_is_in_arplace_model_path(tmp_path, monkeypatch):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.copy(models_dir() / "panda_arm.urdf", elsewhere / "arm_abs.urdf")
    desc = make_robot(
        tmp_path / "r", yaml_edit=lambda t: t.replace("file: panda_arm.urdf", f"file: {elsewhere / 'arm_abs.urdf'}")
    )
    with pytest.raises(ConfigError, match="outside the folders"):
        load_robot(desc)
    monkeypatch.setenv("ARPLACE_MODEL_PATH", str(elsewhere))
    assert load_robot(desc).description.model_file(1) == (elsewhere / "arm_abs.urdf").resolve()


# 2. Names that go into file names are names.


@pytest.mark.parametrize(
    "field, value",
    [("name", "y/../../../../victim/important"), ("arm", "y/../../../../victim/important"), ("name", "..")],
)
def test_a_name_with_path_parts_is_refused_at_load_before_anything_is_written(tmp_path, field, value):
    edit = (
        (lambda t: t.replace("name: ridgeback_panda", f"name: '{value}'"))
        if field == "name"
        else (lambda t: t.replace("  - name: arm\n", f"  - name: '{value}'\n"))
    )
    desc = make_robot(tmp_path / "robots" / "r", yaml_edit=edit)
    p = run_cli(
        "demo", "--robot", desc, "--profile", "tiny", "--out", tmp_path / "out", "--cache-dir", tmp_path / "cache"
    )
    assert p.returncode == 2 and ("name must be" in p.stderr), p.stderr
    assert not (tmp_path / "victim").exists() and not (tmp_path / "out").exists()


def test_output_names_stay_in_their_folder(tmp_path):
    assert files.child_path(tmp_path, "capmap-r-arm.npz") == tmp_path / "capmap-r-arm.npz"
    for bad in ("../x.npz", "a/b.npz", "..", ""):
        with pytest.raises(files.FileError, match="not a file name"):
            files.child_path(tmp_path, bad)


# 3. Nothing hangs.


def test_a_named_pipe_as_a_model_file_is_refused_at_once(tmp_path):
    desc = make_robot(tmp_path / "r")
    (tmp_path / "r" / "panda_arm.urdf").unlink()
    os.mkfifo(tmp_path / "r" / "panda_arm.urdf")
    t0 = time.monotonic()
    p = run_cli("scene", "--robot", desc, "--html", tmp_path / "s.html", timeout=120)
    assert p.returncode == 2 and "not a regular file" in p.stderr and "add_model panda: file" in p.stderr
    assert time.monotonic() - t0 < 60


def test_an_episode_goal_off_the_map_is_refused_before_drake_runs():
    t0 = time.monotonic()
    p = run_cli("episode", "--strategy", "goal", "--goal", "1e6", "1e6", timeout=120)
    assert p.returncode == 2 and "base_goal" in p.stderr and "off the map" in p.stderr
    assert time.monotonic() - t0 < 60


def test_an_unresolvable_meshcat_host_is_refused_at_once():
    t0 = time.monotonic()
    p = run_cli("scene", "--meshcat-host", "loclhost.invalid", "--html", "/dev/null", timeout=60)
    assert p.returncode == 2 and "--meshcat-host" in p.stderr and "cannot be resolved" in p.stderr
    p = run_cli("scene", "--meshcat-host", "192.0.2.1", "--html", "/dev/null", timeout=60)
    assert p.returncode == 2 and "not an address of this machine" in p.stderr
    assert time.monotonic() - t0 < 60


# 4. Numbers in a description and a PDM are checked.


@pytest.mark.parametrize(
    "old, new, field",
    [
        ("  speed: 0.4\n", "  speed: 0\n", "base.speed"),
        ("  speed: 0.4\n", "  speed: .nan\n", "base.speed"),
        ("  speed: 0.4\n", "  speed: -1\n", "base.speed"),
        ("  turn_speed: 0.8\n", "  turn_speed: .inf\n", "base.turn_speed"),
        ("      friction: 0.8\n", "      friction: .inf\n", "arms[0].gripper.friction"),
        ("      pad_center: -0.0125\n", "      pad_center: .nan\n", "arms[0].gripper.pad_center"),
        ("size: [0.96, 0.793]", "size: [0.96, .nan]", "base.footprint.size[1]"),
    ],
)
def test_description_numbers_out_of_range_are_refused_naming_the_field(tmp_path, old, new, field):
    desc = make_robot(tmp_path / "r", yaml_edit=lambda t: t.replace(old, new, 1))
    assert new in desc.read_text()
    with pytest.raises(ConfigError) as e:
        load_robot(desc)
    assert field in str(e.value) and str(desc) in str(e.value)


def test_the_unchanged_copy_loads(tmp_path):
    robot = load_robot(make_robot(tmp_path / "r"))
    assert robot.name == "ridgeback_panda" and robot.arm_names() == ["arm"]


def _meta(change):
    def edit(arrays):
        meta = json.loads(arrays["meta"].tobytes().decode())
        change(meta)
        arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)

    return edit


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda a: a.__setitem__("T_min_", a["T_max_"] + 0.1), "exceeds T_max_"),
        (lambda a: a["W_"].__setitem__((0, 0), 1e300), "array W_ holds coefficients"),
        (_meta(lambda m: m.__setitem__("extrapolation_margin", -0.5)), "extrapolation_margin"),
        (lambda a: a.__setitem__("P_", 3 * a["P_"]), "orthonormal"),
    ],
)
def test_a_pdm_with_impossible_values_is_refused(pdm_file, tmp_path, change, match):
    assert PointDistributionModel.load(pdm_file).n_modes_ >= 1  # the valid one loads
    rewrite_npz(pdm_file, tmp_path / "bad.npz", change)
    with pytest.raises(PdmError, match=match):
        PointDistributionModel.load(tmp_path / "bad.npz")


# 5. A trial spec cannot make a worker read any file.


@pytest.mark.parametrize(
    "robot, match",
    [("/etc/passwd", r"\.yaml"), ("/etc/x.yaml", "outside the folders"), ("robots/mine.yaml", "relative path")],
)
def test_a_spec_naming_a_robot_outside_the_allowed_folders_is_refused_unread(robot, match, tmp_path):
    with pytest.raises(ConfigError, match=match) as e:
        TrialSpec(robot=robot).validate()
    assert "root:" not in str(e.value)
    text = TrialSpec(seed=3).to_json()[:-1] + f',"robot":{json.dumps(robot)}}}'
    with pytest.raises(ConfigError, match=match):
        TrialSpec.from_json(text)
    # The user's own robot folder is trusted once it is loaded, and so are older specs naming it.
    desc = make_robot(tmp_path / "r")
    load_robot(desc)
    assert TrialSpec(robot=str(desc.resolve())).validate().robot == str(desc.resolve())


def test_a_robot_is_known_by_its_content_not_by_its_path(tmp_path):
    from arplace_drake.robot.loaded import ROBOTS_VARIABLE, SPEC_NAME

    a = load_robot(make_robot(tmp_path / "a"))
    moved = load_robot(make_robot(tmp_path / "elsewhere" / "b"))  # the same files in another folder
    assert SPEC_NAME.fullmatch(a.spec_robot) and a.spec_robot.startswith("ridgeback_panda@")
    assert moved.spec_robot == a.spec_robot
    retucked = load_robot(
        make_robot(tmp_path / "c", yaml_edit=lambda t: t.replace("tuck: [0.0, -1.65,", "tuck: [0.0, -1.6,"))
    )
    assert retucked.spec_robot != a.spec_robot
    desc = make_robot(tmp_path / "d")
    arm = tmp_path / "d" / "panda_arm.urdf"
    arm.write_text(arm.read_text().replace("<robot", "<!-- a byte changed -->\n<robot", 1))
    assert load_robot(desc).spec_robot != a.spec_robot
    # Specs name it so; their ids follow; a process finds it by name among what it loaded ...
    spec = TrialSpec(robot=a.spec_robot, arm="arm").validate()
    assert load_robot(spec.robot).spec_robot == a.spec_robot
    assert TrialSpec(robot=moved.spec_robot, arm="arm").trial_id == spec.trial_id
    assert TrialSpec(robot=retucked.spec_robot, arm="arm").trial_id != spec.trial_id
    # ... or, in a fresh process (a worker), in the description files ARPLACE_ROBOTS lists.
    code = f"from arplace_drake.robot import load_robot; print(load_robot({a.spec_robot!r}).name)"
    env = {k: v for k, v in os.environ.items() if k != ROBOTS_VARIABLE}
    p = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=300,
        env={**env, ROBOTS_VARIABLE: str(tmp_path / "elsewhere" / "b" / "robot.yaml")},
    )
    assert p.returncode == 0 and p.stdout.strip() == "ridgeback_panda", p.stderr
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert p.returncode != 0 and "is not known here" in p.stderr and ROBOTS_VARIABLE in p.stderr


# 6. The low ones.


def test_a_huge_name_is_not_echoed_and_the_file_is_named_once(tmp_path):
    huge = "x" * 2_000_000
    desc = make_robot(tmp_path / "r", yaml_edit=lambda t: t.replace("name: ridgeback_panda", "name: " + huge))
    with pytest.raises(ConfigError) as e:
        load_robot(desc)
    msg = str(e.value)
    assert len(msg) < 400 and msg.count(str(desc)) == 1 and "name must be" in msg


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--cup-true", "5", "5"], "cup_true"),
        (["--look", "1e9"], "--look"),
        (["--seed", str(10**30)], "--seed"),
        (["--cup", "9", "9"], "cup_mean"),
    ],
)
def test_episode_arguments_are_checked_before_the_work(argv, match):
    p = run_cli("episode", "--strategy", "goal", "--goal", "0.05", "-0.8", *argv, timeout=120)
    assert p.returncode == 2 and match in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()[-1]) < 400


def test_a_forged_chunk_is_not_taken_into_a_resumed_build(tmp_path):
    from arplace_drake import capability_map as cm
    from arplace_drake.capability_map.chunks import ChunkStore

    config = cm.CapabilityMapConfig(voxel_size=0.2, n_points=20, n_rolls=4)
    fresh = cm.build(config)
    work = tmp_path / "w"
    store = ChunkStore(work, cm.map_hash(config))
    bits = np.ones((5, config.n_points, config.n_rolls), bool)
    store.save(0, bits)  # a genuine chunk of this build's hash loads ...
    assert len(store.load_all(len(fresh.reachability_index), config.n_points * config.n_rolls)) == 1
    # ... a chunk whose bits were changed afterwards, or that was written without the checksum, is not.
    import io

    forged = io.BytesIO()
    np.savez_compressed(forged, packed=np.packbits(bits.reshape(-1)), shape=np.array(bits.shape))
    (work / "chunk_00000000.npz").write_bytes(forged.getvalue())
    (work / "chunk_00000005.npz").write_bytes(forged.getvalue())
    assert store.load_all(len(fresh.reachability_index), config.n_points * config.n_rolls) == []
    store.save(0, bits)
    with np.load(work / "chunk_00000000.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays["packed"] = np.zeros_like(arrays["packed"])
    np.savez_compressed(work / "chunk_00000000.npz", **arrays)
    m = cm.build(config, workdir=work)
    assert np.array_equal(m._bits(), fresh._bits())


def test_an_unknown_package_in_arm_model_is_one_line_and_exit_2(tmp_path):
    p = run_cli(
        "capmap",
        "build",
        "--arm-model",
        "package://nopkg/arm.urdf",
        "--mount-frame",
        "a",
        "--tcp-frame",
        "b",
        "--backend",
        "numeric",
        "--out",
        tmp_path / "m.npz",
        "--cache-dir",
        tmp_path / "c",
    )
    assert p.returncode == 2 and "no package 'nopkg' is known" in p.stderr
    assert "Failure at" not in p.stderr and not (tmp_path / "m.npz").exists()


def test_a_cache_dir_that_is_a_file_is_named(tmp_path, capsys):
    (tmp_path / "file").write_text("x")
    with pytest.raises(SystemExit):
        cli.main(["capmap", "build", "--cache-dir", str(tmp_path / "file" / "sub"), "--out", str(tmp_path / "m.npz")])
    assert "--cache-dir" in capsys.readouterr().err
    code = subprocess.run(
        [PY, "-m", "arplace_drake.cli", "capmap", "build", "--out", str(tmp_path / "m.npz")],
        capture_output=True,
        text=True,
        env={**os.environ, "ARPLACE_CACHE_DIR": str(tmp_path / "file")},
    )
    assert code.returncode == 2 and "cache folder" in code.stderr and "give --cache-dir" in code.stderr


def test_an_html_output_that_cannot_be_written_is_refused_before_the_episode(tmp_path):
    (tmp_path / "f").write_text("x")
    t0 = time.monotonic()
    p = run_cli("episode", "--strategy", "goal", "--goal", "0.05", "-0.8", "--html", tmp_path / "f" / "e.html")
    assert p.returncode == 2 and "--html recording" in p.stderr and "is not a folder" in p.stderr
    assert ".tmp" not in p.stderr and time.monotonic() - t0 < 60
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):
            return  # root may write anywhere: a read-only folder is no obstacle
        p = run_cli("episode", "--strategy", "goal", "--goal", "0.05", "-0.8", "--html", ro / "e.html")
        assert p.returncode == 2 and "--html recording" in p.stderr and "not writable" in p.stderr
    finally:
        ro.chmod(0o700)


def test_atomic_write_into_a_file_as_folder_names_the_file_not_a_temporary(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(files.FileError) as e:
        files.atomic_write(tmp_path / "f" / "out.html", b"x")
    assert "out.html" in str(e.value) and ".tmp" not in str(e.value)


def test_a_pdm_that_is_a_folder_is_called_a_folder(tmp_path):
    (tmp_path / "pdm.npz").mkdir()
    p = run_cli("episode", "--pdm", tmp_path / "pdm.npz")
    assert p.returncode == 2 and "is a folder" in p.stderr and "no such PDM" not in p.stderr


def test_a_deeply_nested_scenario_names_its_file(tmp_path):
    (tmp_path / "deep.yaml").write_text("cup: " + "[" * 5000 + "]" * 5000 + "\n")
    (tmp_path / "deep2.yaml").write_text("cup: " + "{a: " * 3000 + "1" + "}" * 3000 + "\n")
    for name in ("deep.yaml", "deep2.yaml"):
        p = run_cli("scene", "--scenario", tmp_path / name, "--html", tmp_path / "s.html")
        assert p.returncode == 2 and name in p.stderr and "nested more than" in p.stderr
        assert "RecursionError" not in p.stderr


def test_a_map_beyond_the_build_memory_bound_is_refused_whatever_memory_is_free(tmp_path, monkeypatch):
    from arplace_drake.capability_map import builder

    monkeypatch.setattr(builder.pathlib.Path, "read_text", lambda self: "MemAvailable: 1000000000 kB\n")
    assert builder.available_memory() == builder.MAX_BUILD_BYTES  # a terabyte free: still 4 GiB
    p = run_cli("capmap", "build", "--voxel-size", "0.01", "--out", tmp_path / "m.npz", "--cache-dir", tmp_path / "c")
    assert p.returncode == 2 and "GiB of memory" in p.stderr and not (tmp_path / "c").exists()


def test_human_positions_beyond_the_world_are_refused(tmp_path):
    from arplace_drake import humans

    header = ",".join(humans.TRACK_COLUMNS) + "\n"
    (tmp_path / "ok.csv").write_text(header + "0,1,1.5,-2,0,1,1,1\n")
    assert humans.load_tracks(tmp_path / "ok.csv").shape == (1, 8)
    (tmp_path / "t.csv").write_text(header + "0,1,1e308,0,0,0,0,1\n")
    with pytest.raises(humans.HumanDataError, match="row 2, column x: '1e308' m is more than 100 m"):
        humans.load_tracks(tmp_path / "t.csv")


COLLECTOR = """
import sys, time
from arplace_drake.trials import Outcome, TrialResult, TrialSpec, TrialStore, run_trials
log = open(sys.argv[2], "a")
def slow_trial(spec):
    log.write(spec.trial_id + "\\n"); log.flush()
    time.sleep(0.05)
    return TrialResult(trial_id=spec.trial_id, outcome=Outcome.SUCCESS, cup_true=list(spec.cup_mean),
                       cup_estimate=list(spec.cup_mean), base_pose=[*spec.base_goal, 0.0], timings={})
specs = [TrialSpec(seed=s) for s in range(60)]
with TrialStore(sys.argv[1]) as store:
    out = run_trials(specs, store=store, workers=1, trial_fn=slow_trial)
print(len(out))
"""


def test_two_collectors_started_together_do_the_work_once(tmp_path):
    store = tmp_path / "t.sqlite"
    TrialStore(store).close()
    procs = [
        subprocess.Popen(
            [PY, "-c", COLLECTOR, str(store), str(tmp_path / f"log{i}")], stdout=subprocess.PIPE, text=True
        )
        for i in range(2)
    ]
    outs = [p.communicate(timeout=300)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0] and [o.strip() for o in outs] == ["60", "60"]
    runs = [(tmp_path / f"log{i}").read_text().split() for i in range(2)]
    assert len(runs[0]) + len(runs[1]) == 60 and len(set(runs[0]) | set(runs[1])) == 60
    assert min(len(r) for r in runs) > 0  # both did a share
    with TrialStore(store, readonly=True) as s:
        assert s.count() == 60


def test_a_killed_collectors_leases_do_not_hold_up_the_next_run(tmp_path):
    specs = [TrialSpec(seed=s) for s in range(4)]
    with TrialStore(tmp_path / "t.sqlite") as store:
        dead = f"{__import__('socket').gethostname()}:999999999:dead"
        for s in specs:
            assert store.claim(s.trial_id, dead, 3600) == "run"
        t0 = time.monotonic()
        results = run_trials(specs, store=store, workers=1, trial_fn=quick)
        assert len(results) == 4 and time.monotonic() - t0 < 5
        assert store.claim(specs[0].trial_id, dead, 3600) == "done"


def test_a_worker_error_keeps_its_reason_on_the_first_line(tmp_path):
    p = subprocess.run(
        [
            PY,
            "-c",
            "import sys; sys.path.insert(0, sys.argv[1])\n"
            "from support import broken\n"
            "from arplace_drake.trials import TrialSpec, run_trials\n"
            "try:\n    run_trials([TrialSpec(seed=1)], workers=2, trial_fn=broken)\n"
            "except Exception as e:\n    print(str(e).splitlines()[0])\n",
            str(pathlib.Path(__file__).parent),
        ],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert re.search(r"raised 'ValueError: the gripper melted'", p.stdout), p.stdout + p.stderr


def test_a_robot_whose_urdfs_have_no_transmissions_gets_its_actuators_in_code(tmp_path):
    """URDFs as they often ship: no <transmission>. The files stay as they are; the plant drives every joint."""
    desc = make_robot(tmp_path / "r")
    for name in ("ridgeback.urdf", "panda_arm.urdf"):
        path = tmp_path / "r" / name
        text = re.sub(r"<transmission.*?</transmission>", "", path.read_text(), flags=re.S)
        assert "<transmission" not in text
        path.write_text(text)
    robot = load_robot(desc)
    from pydrake.multibody.plant import MultibodyPlant

    from arplace_drake.robot import AddRobot

    plant = MultibodyPlant(0.0)
    models = AddRobot(plant, robot.description)
    plant.Finalize()
    actuated = {
        plant.get_joint_actuator(i).joint().name() for m in models.all() for i in plant.GetJointActuatorIndices(m)
    }
    d = robot.description
    assert actuated == {*d.base.joints, *d.arms[0].joints, *d.arms[0].gripper.finger_joints}
    # A robot whose files have their transmissions gets no second actuator on any joint.
    for name in ("ridgeback_panda", "b21"):
        plant = MultibodyPlant(0.0)
        AddRobot(plant, load_robot(name).description)
        plant.Finalize()
        joints = [plant.get_joint_actuator(i).joint().name() for i in plant.GetJointActuatorIndices()]
        assert len(joints) == len(set(joints)), name
    # The same physics trial as the built-in's, with the same outcome.
    from arplace_drake.trials import TrialRunner

    spec = dict(arm="arm", base_goal=[0.05, -0.95], seed=1, judge="physics")
    mine = TrialRunner(robot=robot).run(TrialSpec(robot=robot.spec_robot, **spec))
    builtin = TrialRunner(robot="ridgeback_panda").run(TrialSpec(robot="ridgeback_panda", **spec))
    assert mine.outcome == builtin.outcome and mine.outcome.value == "success", (mine.detail, builtin.detail)
