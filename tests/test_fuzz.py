"""Fuzzed inputs: every bad file gives a clear error naming the problem, the CLI prints one
line (no traceback), and no existing artefact changes."""

import hashlib
import pathlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from arplace_drake import cli
from arplace_drake.capability_map import CapabilityMap, CapabilityMapConfig, CapabilityMapError, build
from arplace_drake.errors import ArplaceError, ConfigError
from arplace_drake.humans import (
    DemonstrationConfig,
    HumanDataError,
    load_events,
    load_tracks,
    simulate,
    write_demonstrations,
)
from arplace_drake.scenario import ArplaceScenario, load_scenario
from arplace_drake.trials import TrialStore, TrialStoreError
from arplace_drake.yaml_io import load_yaml

SETTINGS = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
SCENARIO = (pathlib.Path(__file__).resolve().parents[1] / "models" / "scenarios" / "default.yaml").read_text()
BAD_VALUES = [
    "nan",
    ".nan",
    ".inf",
    "-.inf",
    "'text'",
    "[]",
    "[1, 2]",
    "{}",
    "null",
    "",
    "1e999",
    "true",
    "{x: 1}",
    "0x10",
    "'0.1'",
]


def _digest(path) -> str:
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


@st.composite
def mutated_yaml(draw, text: str):
    lines = text.splitlines()
    kind = draw(st.sampled_from(["value", "drop", "unknown", "garbage", "truncate"]))
    if kind == "value":  # one value of a flow map made bad
        keys = [
            (i, k)
            for i, line in enumerate(lines)
            if not line.startswith("#")
            for k in ("x:", "y:", "yaw:", "theta:", "arm:")
        ]
        i, k = draw(st.sampled_from([(i, k) for i, k in keys if k in lines[i]]))
        head, tail = lines[i].split(k, 1)
        rest = tail.split(",", 1)
        end = "}" if len(rest) == 1 and tail.strip().endswith("}") else ""
        lines[i] = head + k + " " + draw(st.sampled_from(BAD_VALUES)) + (("," + rest[1]) if len(rest) > 1 else end)
    elif kind == "drop":
        body = [i for i, line in enumerate(lines) if line and not line.startswith("#")]
        del lines[draw(st.sampled_from(body))]
    elif kind == "unknown":
        lines.append(draw(st.sampled_from(["colour: red", "cup: {x: 0.0, y: -0.2, z: 1.0}", "tabel: {x: 0}"])))
    elif kind == "garbage":
        lines.insert(draw(st.integers(0, len(lines))), draw(st.text(min_size=1, max_size=30)))
    else:
        cut = draw(st.integers(0, len(text)))
        return text[:cut]
    return "\n".join(lines)


@SETTINGS
@given(mutated_yaml(SCENARIO))
def test_fuzzed_scenarios_load_or_fail_with_a_config_error(text):
    try:
        scenario = load_scenario(data=text)
    except ConfigError as e:
        assert str(e) and "\n" not in str(e).strip()
    else:
        assert isinstance(scenario, ArplaceScenario)
        assert all(np.isfinite([scenario.table.x, scenario.table.y, scenario.cup.x, scenario.cup.y]))


@pytest.mark.parametrize(
    "key, value, read",
    [
        (
            "table",
            "{x: 0.5, y: -0.25, yaw: 0.3}",
            lambda sc: (sc.table.x, sc.table.y, sc.table.yaw) == (0.5, -0.25, 0.3),
        ),
        ("cup", "{x: 0.2, y: -0.1}", lambda sc: (sc.cup.x, sc.cup.y) == (0.2, -0.1)),
        ("robot_start", "{x: 1.0, y: -1.2, theta: 2.0}", lambda sc: sc.robot_start.theta == 2.0),
        ("arm", "left", lambda sc: sc.arm == "left"),
    ],
)
def test_valid_edits_of_the_default_scenario_load_and_carry_their_values(key, value, read):
    """The other side of the fuzz test: a loader that refused everything would pass it."""
    lines = [line for line in SCENARIO.splitlines() if not line.startswith(f"{key}:")]
    assert read(load_scenario(data="\n".join(lines + [f"{key}: {value}"])))
    default = load_scenario(data=SCENARIO)
    assert (default.table, default.cup, default.arm) == (load_scenario().table, load_scenario().cup, "")


@pytest.mark.parametrize(
    "text, names",
    [
        ("table: {x: .nan, y: 0.0, yaw: 0.0}", "table"),
        ("cup: {x: 0.0, y: .inf}", "cup"),
        ("cup: {x: 0.0, y: -0.2, z: 1.0}", "z"),
        ("colour: red", "colour"),
        ("arm: 'mid dle'", "arm"),
        ("cup: [0.0, -0.2]", "cup"),
        ("table: {x: 'a', y: 0.0, yaw: 0.0}", "x"),
        ("cup: {x: 0.9, y: 0.0}", "off the table"),
    ],
)
def test_bad_scenarios_name_the_problem(text, names):
    with pytest.raises(ConfigError, match=names):
        load_scenario(data=text)


# The values of MAP_VALUES that a key of CapabilityMapConfig accepts, worked out by hand from
# the schema and YAML 1.1 (0x10 is the integer 16; nan and 1e999, without a dot, are strings).
MAP_VALUES = BAD_VALUES + ["-1", "0", "[j1, j1]", "drake", "0.1", "8", "analytic"]
VALID_MAP_VALUES = {
    "voxel_size": {"0.1"},
    "n_points": {"0x10", "8"},
    "n_rolls": {"0x10", "8"},
    "backend": {"drake", "analytic"},
    "arm_joints": {"[]", "[j1, j1]"},
    "arm_model": {"'text'", "'0.1'", "drake", "analytic", "nan", "1e999"},
}


@SETTINGS
@given(st.sampled_from(sorted(VALID_MAP_VALUES)), st.sampled_from(MAP_VALUES))
def test_fuzzed_capability_map_configs_load_exactly_when_valid(key, value):
    """A valid value loads (and is the value written); any other fails with a ConfigError naming the key."""
    try:
        config = load_yaml(CapabilityMapConfig, data=f"{key}: {value}", what="arm.yaml")
    except ConfigError as e:
        assert value not in VALID_MAP_VALUES[key], f"{key}: {value} is valid but was refused: {e}"
        assert "arm.yaml" in str(e) and (key in str(e) or "YAML" in str(e)) and "\n" not in str(e)
    else:
        assert value in VALID_MAP_VALUES[key], f"{key}: {value} was accepted"
        assert config.voxel_size > 0 and config.n_points > 0 and config.n_rolls > 0
        assert str(getattr(config, key)).replace("'", "").replace("[", "").replace("]", "").replace(
            " ", ""
        ) in value.replace("'", "").replace("[", "").replace("]", "").replace(" ", "").replace("0x10", "16")


@pytest.fixture(scope="module")
def human_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("humans")
    demo = simulate(
        DemonstrationConfig(
            cup_positions=[[0.0, -0.2]], demos_per_position=2, counter_visits=1, passers_by=1, random_seed=1
        )
    )
    write_demonstrations(demo, folder)
    return folder


@SETTINGS
@given(st.data())
def test_fuzzed_human_data_loads_or_fails_naming_the_row(human_files, tmp_path, data):
    name = data.draw(st.sampled_from(["tracks.csv", "events.csv"]))
    lines = (human_files / name).read_text().splitlines()
    head, body = lines[0], lines[1:]
    kind = data.draw(
        st.sampled_from(["shuffle", "drop_rows", "garbage_field", "garbage_row", "truncate", "drop_column", "empty"])
    )
    if kind == "shuffle":
        body = data.draw(st.permutations(body))
    elif kind == "drop_rows":
        body = [r for r in body if data.draw(st.booleans())]
    elif kind == "garbage_field":
        i = data.draw(st.integers(0, len(body) - 1))
        fields = body[i].split(",")
        bad = data.draw(st.sampled_from(["nan", "", "abc", "inf", "1e999"]))
        fields[data.draw(st.integers(0, len(fields) - 1))] = bad
        body[i] = ",".join(fields)
    elif kind == "garbage_row":
        body.insert(data.draw(st.integers(0, len(body))), data.draw(st.text(max_size=40)).replace("\n", " "))
    elif kind == "truncate":
        text = "\n".join([head] + body)
        body = text[: data.draw(st.integers(len(head), len(text)))].splitlines()[1:]
    elif kind == "drop_column":
        head = ",".join(head.split(",")[:-1])
    else:
        body = []
    path = tmp_path / name
    path.write_text("\n".join([head] + body) + "\n")
    loader = load_tracks if name == "tracks.csv" else load_events
    try:
        loader(path)
    except HumanDataError as e:
        assert str(path) in str(e)  # names the file (and the row or column)


@pytest.fixture(scope="module")
def artefacts(tmp_path_factory):
    """A real capability map file and a real trial store."""
    from arplace_drake.trials import Outcome, TrialResult, TrialSpec

    folder = tmp_path_factory.mktemp("artefacts")
    build(CapabilityMapConfig(voxel_size=0.2, n_points=20, n_rolls=4)).save(folder / "map.npz")
    with TrialStore(folder / "store.sqlite") as store:
        for i in range(300):
            spec = TrialSpec(base_goal=[0.001 * i, -0.8], seed=i)
            store.add(
                spec,
                TrialResult(
                    trial_id=spec.trial_id,
                    outcome=Outcome.SUCCESS,
                    cup_true=[0.0, -0.2],
                    cup_estimate=[0.0, -0.2],
                    base_pose=[0.0, -0.8, 1.5],
                    timings={},
                ),
            )
    return folder


def _corrupt(data: bytes, how: str, at: float, junk: bytes) -> bytes:
    i = int(at * len(data))
    if how == "truncate":
        return data[:i]
    if how == "overwrite":
        return data[:i] + junk + data[i + len(junk) :]
    return junk  # replaced by random bytes


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    st.sampled_from(["truncate", "overwrite", "random"]), st.floats(0.0, 0.999), st.binary(min_size=1, max_size=4096)
)
def test_corrupted_map_and_store_files_are_refused_and_left_unchanged(artefacts, tmp_path, how, at, junk):
    for name, opener, error in (
        ("map.npz", CapabilityMap.load, CapabilityMapError),
        ("store.sqlite", TrialStore, TrialStoreError),
    ):
        good = (artefacts / name).read_bytes()
        bad = _corrupt(good, how, at, junk)
        if bad == good:
            continue
        path = tmp_path / name
        path.write_bytes(bad)
        before = _digest(path)
        if name == "store.sqlite" and not bad:
            with TrialStore(path) as empty:  # an empty file is an empty store
                assert empty.count() == 0
            continue
        try:
            opened = opener(path)
        except error as e:
            assert str(path) in str(e)
        else:
            # A change the format cannot see (e.g. in a page's free space) must still read back whole.
            if name == "store.sqlite":
                with opened:
                    assert opened.count() == 300
        assert _digest(path) == before, f"{name} was changed by opening it"
        for suffix in ("-wal", "-shm"):
            pathlib.Path(str(path) + suffix).unlink(missing_ok=True)


@pytest.mark.parametrize(
    "argv, file_text, match",
    [
        (["scene", "--scenario", "{f}"], "cup: {x: 5.0, y: 0.0}", "off the table"),
        (["capmap", "info", "{f}"], "not a zip file", "not a readable capability map"),
        (["collect", "--random", "3", "--store", "{f}"], "SQLite format 3\x00 but not really", "not a trial store"),
        (["collect", "--specs", "{f}", "--store", "{f}.sqlite"], '{"seed": "x"}\n', "not a TrialSpec|seed"),
        (["humans", "learn", "--data", "{d}"], None, "tracks.csv"),
    ],
)
def test_cli_prints_one_line_and_exit_2_and_keeps_the_file(tmp_path, capsys, argv, file_text, match):
    f = tmp_path / "input"
    if file_text is not None:
        f.write_text(file_text)
        before = _digest(f)
    argv = [a.replace("{f}", str(f)).replace("{d}", str(tmp_path / "no-such-folder")) for a in argv]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("arplace: error:") and len(err.splitlines()) == 1 and "Traceback" not in err
    assert __import__("re").search(match, err), err
    if file_text is not None:
        assert _digest(f) == before


def test_arplace_error_is_the_one_base_of_input_errors():
    for e in (ConfigError, CapabilityMapError, TrialStoreError, HumanDataError):
        assert issubclass(e, ArplaceError)
