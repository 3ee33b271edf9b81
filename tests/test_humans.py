"""Human demonstrations: the §IV pipeline recovers known places; loaders refuse bad files."""

import math

import numpy as np
import pytest

from arplace_drake import humans as dut
from arplace_drake.humans import simulation as simulate_module
from arplace_drake.table import TABLE_HEIGHT, training_tasks


@pytest.fixture(scope="module")
def demos():
    return dut.simulate(dut.DemonstrationConfig(random_seed=4))


@pytest.fixture(scope="module")
def model(demos):
    return dut.HumanPlaceModel().fit(demos.tracks, demos.events)


def test_true_standing_places_are_recovered_within_10cm(demos, model):
    for cup in training_tasks():
        for action in ("picked_up", "put_down"):
            true = np.array([t["stand"] for t in demos.truth if t["cup"] == cup and t["event"] == action])
            if len(true) == 0:
                continue
            learnt = model.stand_positions(action, cup, radius=0.01) + cup
            assert np.linalg.norm(learnt.mean(axis=0) - true.mean(axis=0)) < 0.10, (cup, action)


def test_no_place_is_reported_for_the_distractors(demos, model):
    counter = np.asarray(dut.DemonstrationConfig().counter)
    # The counter visits form a cluster, but no object event happens there ...
    assert any(np.linalg.norm(p.centre - counter) < 0.3 for p in model.places_)
    assert all(np.linalg.norm(p.centre - counter) > 1.0 for p in model.action_places)
    assert model.most_probable_action(counter) is None
    # ... and every place of an action is at the table's robot-side edge.
    assert all(-0.8 < p.centre[1] < -0.4 for p in model.action_places)


def test_actions_are_attributed_to_the_right_person(demos, model):
    right = sum(
        s is not None and model.segments_[s].person_id == t["person_id"]
        for (_, s), t in zip(model.attributions_, demos.truth)
    )
    assert right / len(demos.truth) >= 0.95
    assert model.most_probable_action([0.0, -0.55]) == "picked_up"  # 70 % of demos pick up


def test_human_place_lies_where_people_can_reach_the_cup(model):
    """Against the reach model: a person of median stature at each hull vertex, facing the
    table, reaches the cup with the arm at most fully extended."""
    median = dut.Person("m", 0.5 * (simulate_module.STATURE["m"][0] + simulate_module.STATURE["f"][0]))
    for cup in training_tasks():
        place = model.place_for("picked_up", cup)
        for rel in place.hull:
            stand = np.asarray(cup) + rel
            right = np.array([1.0, 0.0])  # facing the table (+y), the right shoulder is towards +x
            shoulder = np.append(stand + median.shoulder_offset * right, median.shoulder_height)
            d = np.linalg.norm(np.array([cup[0], cup[1], TABLE_HEIGHT + 0.05]) - shoulder)
            assert d <= median.reach * 1.1, (cup, rel, d)
            assert stand[1] < -0.4  # in front of the table, not under it


def test_hull_distance_is_zero_inside_and_matches_brute_force_outside():
    rng = np.random.default_rng(0)
    place = dut.HumanPlace(rng.normal(0, 0.1, (30, 2)))
    h = np.vstack([place.hull, place.hull[:1]])
    dense = np.concatenate([a + (b - a) * np.linspace(0, 1, 400)[:, None] for a, b in zip(h, h[1:])])
    pts = rng.uniform(-0.6, 0.6, (500, 2))
    d = place.distance(pts)
    from matplotlib.path import Path

    inside = Path(place.hull).contains_points(pts)
    assert np.all(d[inside] == 0.0)
    brute = np.linalg.norm(pts[~inside, None] - dense[None], axis=2).min(axis=1)
    np.testing.assert_allclose(d[~inside], brute, atol=2e-3)


def test_round_trip_through_the_file_format(demos, tmp_path):
    tp, ep = dut.write_demonstrations(demos, tmp_path)
    tracks, events = dut.load_tracks(tp), dut.load_events(ep)
    np.testing.assert_allclose(tracks, demos.tracks, atol=1e-3)
    assert [e[2] for e in events] == [e[2] for e in demos.events]


def _write(tmp_path, text):
    p = tmp_path / "tracks.csv"
    p.write_text(text)
    return p


HEADER = "time,person_id,x,y,heading,hand_x,hand_y,hand_z\n"


def test_loader_names_missing_columns(tmp_path):
    with pytest.raises(dut.HumanDataError, match="missing column.*hand_z"):
        dut.load_tracks(_write(tmp_path, "time,person_id,x,y,heading,hand_x,hand_y\n0,1,0,0,0,0,0\n"))


def test_loader_names_row_and_column_of_garbage(tmp_path):
    text = HEADER + "0.00,1,0,0,0,0,0,1\n0.04,1,0,zero,0,0,0,1\n"
    with pytest.raises(dut.HumanDataError, match=r"row 3, column y: 'zero' is not a number"):
        dut.load_tracks(_write(tmp_path, text))
    with pytest.raises(dut.HumanDataError, match=r"row 2, column x: 'nan' is not finite"):
        dut.load_tracks(_write(tmp_path, HEADER + "0.00,1,nan,0,0,0,0,1\n"))


def test_loader_refuses_unsorted_timestamps(tmp_path):
    text = HEADER + "0.08,1,0,0,0,0,0,1\n0.04,1,0,0,0,0,0,1\n"
    with pytest.raises(dut.HumanDataError, match="row 3, column time.*sorted"):
        dut.load_tracks(_write(tmp_path, text))


def test_loader_refuses_unknown_events(tmp_path):
    p = tmp_path / "events.csv"
    p.write_text("time,object_id,event,x,y\n1.0,cup,juggled,0,0\n")
    with pytest.raises(dut.HumanDataError, match="row 2, column event: 'juggled'"):
        dut.load_events(p)


def test_simulation_is_seeded():
    a, b = dut.simulate(dut.DemonstrationConfig(random_seed=9)), dut.simulate(dut.DemonstrationConfig(random_seed=9))
    np.testing.assert_array_equal(a.tracks, b.tracks)
    assert not np.array_equal(a.tracks, dut.simulate(dut.DemonstrationConfig(random_seed=10)).tracks)
    assert math.isclose(np.median(np.diff(np.unique(a.tracks[:, 0]))), 0.04, rel_tol=1e-6)
