"""Many harbours in one batch, berths by name or drawn, and phases relative to the berth (issue 29)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from asvdock.model.geometry import wrap_angle
from asvdock.model.harbour import harbour_from_table, load_harbour, resolve_harbour_path
from asvdock.sim.phase import load_phase
from asvdock.sim.simulator import DockingSimulator
from asvdock.util.config import ConfigError, read_toml
from conftest import cached_phase, variant_phase


def basin():
    return load_harbour("basin")


def turned(harbour_name: str, angle: float, shift: tuple[float, float], name: str):
    """A bundled harbour turned by ``angle`` about the origin and shifted (a file of vertices and poses)."""
    table = read_toml(resolve_harbour_path(harbour_name))
    harbour = load_harbour(harbour_name)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])

    def move(points):
        return (np.asarray(points) @ rotation.T + shift).tolist()

    table = {key: value for key, value in table.items() if key not in ("docking_area", "water", "speed_zone")}
    table["name"] = name
    table["water"] = {"vertices": move(harbour.docking_area.vertices)}
    table["speed_zone"] = {"vertices": move(harbour.speed_zone.vertices), "speed_limit": harbour.speed_limit}
    table["berths"] = [
        {"name": b.name, "pose": [*move(b.pose[None, :2])[0], float(wrap_angle(b.pose[2] + angle))]}
        for b in harbour.berths
    ]
    return harbour_from_table(table, name)


def test_each_vessel_gets_a_harbour_and_its_berth(harbour):
    sim = DockingSimulator(cached_phase("LP4"), 200, harbours=[harbour, basin()])
    sim.reset(np.random.default_rng(0))
    assert 60 < np.sum(sim.harbour_index == 1) < 140
    for k, h in enumerate(sim.harbours):
        rows = sim.harbour_index == k
        np.testing.assert_allclose(sim.target[rows, :2], np.tile(h.berth.pose[:2], (rows.sum(), 1)))
        assert not np.any(sim.scene.contact(sim.eta[rows], np.full(rows.sum(), k)))
    assert not np.any(sim.measurements.l)
    # the same seed draws the same harbours and starts
    again = DockingSimulator(cached_phase("LP4"), 200, harbours=[harbour, basin()])
    again.reset(np.random.default_rng(0))
    np.testing.assert_array_equal(again.harbour_index, sim.harbour_index)
    np.testing.assert_array_equal(again.eta, sim.eta)
    # named at reset, as one or one per vessel
    sim.reset(np.random.default_rng(1), harbours="basin", berths="north quay")
    assert np.all(sim.harbour_index == 1) and np.all(sim.berth_index == 1)
    np.testing.assert_allclose(sim.target[:, :2], np.tile(basin().berths[1].pose[:2], (200, 1)))
    sim.reset(np.random.default_rng(1), indices=np.arange(2), harbours=["trondheim", 1], berths=[0, "west quay"])
    np.testing.assert_array_equal(sim.harbour_index[:2], [0, 1])
    with pytest.raises(ValueError, match="no harbour 'atlantis'"):
        sim.reset(np.random.default_rng(1), harbours="atlantis")
    with pytest.raises(ValueError, match="has no berth 'pier'"):
        sim.reset(np.random.default_rng(1), harbours="basin", berths="pier")


def test_episodes_step_in_their_own_harbour(harbour):
    phase = cached_phase("LP5")
    sim = DockingSimulator(phase, 64, harbours=[harbour, basin()])
    sim.reset(np.random.default_rng(3))
    rng = np.random.default_rng(0)
    for _ in range(40):
        _, reward, terminated, _, _ = sim.step(rng.uniform(-1, 1, (64, 5)))
        assert np.all(np.isfinite(reward))
        ended = np.flatnonzero(terminated)
        if len(ended):
            sim.reset(rng, indices=ended)
    alone = [DockingSimulator(phase, 1, harbours=[h]) for h in (harbour, basin())]
    for i in range(64):
        k = sim.harbour_index[i]
        m = alone[k].scene.measure(sim.eta[i : i + 1], sim.measurements.nu[i : i + 1], sim.target[i : i + 1])
        np.testing.assert_array_equal(m.table[:, 0], sim.measurements.table[:, i])


def test_a_vessel_of_a_batch_of_harbours_is_stepped_bit_for_bit_as_alone(harbour):
    phase = cached_phase("LP4")
    plain = DockingSimulator(phase, 50)
    mixed = DockingSimulator(phase, 50, harbours=[harbour, basin()])
    plain.reset(np.random.default_rng(5))
    mixed.reset(np.random.default_rng(5), harbours=0)  # named: nothing drawn for the harbours
    rng = np.random.default_rng(6)
    for _ in range(30):
        action = rng.uniform(-1, 1, (50, 5))
        first, second = plain.step(action), mixed.step(action)
        np.testing.assert_array_equal(first[0], second[0])
        np.testing.assert_array_equal(first[1], second[1])


def test_harbours_of_a_batch_share_the_speed_limit_and_names(harbour):
    slow = replace(basin(), speed_limit=1.5)
    with pytest.raises(ValueError, match="one speed limit"):
        DockingSimulator(cached_phase("LP4"), 4, harbours=[harbour, slow])
    with pytest.raises(ValueError, match="names must be unique"):
        DockingSimulator(cached_phase("LP4"), 4, harbours=[harbour, harbour])
    with pytest.raises(ValueError, match="one berth rectangle"):
        DockingSimulator(cached_phase("LP2-a"), 4, harbours=[harbour, replace(basin(), berth_width=20.0)])


def test_fenders_need_the_thesis_kind_of_harbour():
    phase = replace(cached_phase("LP3"), harbour=basin(), fender_speed=0.1)
    with pytest.raises(ValueError, match="fenders"):
        DockingSimulator(phase, 2)


def test_a_berth_by_name_or_drawn_per_episode():
    phase = load_phase("LP4", harbour="basin", overrides={"target": {"berth": "north quay"}})
    np.testing.assert_allclose(phase.target_pose, basin().berths[1].pose)
    anywhere = load_phase("LP4", harbour="basin", overrides={"target": {"berth": "any"}})
    sim = DockingSimulator(anywhere, 300)
    sim.reset(np.random.default_rng(0))
    assert 100 < np.sum(sim.berth_index == 1) < 200
    poses = np.array([b.pose for b in basin().berths])
    np.testing.assert_allclose(sim.target[:, :2], poses[sim.berth_index, :2])
    with pytest.raises(ConfigError, match=r"target\.berth: harbour basin has no berth 'south'"):
        load_phase("LP4", harbour="basin", overrides={"target": {"berth": "south"}})
    with pytest.raises(ConfigError, match=r"target\.bert: unknown field; did you mean 'berth'"):
        load_phase("LP4", overrides={"target": {"bert": 0}})


def test_the_thesis_targets_are_relative_to_the_berth(harbour):
    """LP1 and LP3 aim 110.5 m east of Trondheim's berth, expressed in the berth's frame: the thesis's
    (700, 640) exactly there, the same place relative to the berth in any harbour."""
    for name, heading in (("LP1-a", -np.pi / 27), ("LP1-eta", -np.pi / 27), ("LP3", 0.0)):
        phase = cached_phase(name)
        assert phase.target_pose.tolist() == [700.0, 640.0, pytest.approx(heading, abs=1e-15)]
        assert phase.target_pose[2] == (0.0 if name == "LP3" else -0.11635528346628864)
        moved = replace(phase, harbour=turned("trondheim", 1.0, (50.0, -20.0), "turned"))
        berth = moved.harbour.berth.pose
        offset = moved.target_pose[:2] - berth[:2]
        c, s = np.cos(berth[2]), np.sin(berth[2])
        np.testing.assert_allclose(
            [c * offset[0] + s * offset[1], -s * offset[0] + c * offset[1]], [-12.828267, 109.752839], atol=1e-5
        )


def test_sea_headings_relative_to_the_berth_draw_the_thesis_starts():
    absolute = variant_phase(
        "LP5", start={"sea_heading": [-0.9017534468637369, 0.6690428799311596], "sea_heading_reference": "ned"}
    )
    relative = cached_phase("LP5")
    assert relative.start.sea_heading_reference == "berth"
    first = DockingSimulator(absolute, 300).sample_starts(np.random.default_rng(2), 300)
    second = DockingSimulator(relative, 300).sample_starts(np.random.default_rng(2), 300)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
    entrance = load_phase("LP5", harbour="basin", overrides={"start": {"sea_heading_reference": "entrance"}})
    eta, nu_r, *_ = DockingSimulator(entrance, 300).sample_starts(np.random.default_rng(2), 300)
    fast = nu_r[:, 0] > 1.0
    assert fast.sum() > 10 and np.all(np.abs(eta[fast, 2]) <= np.pi / 4 + 1e-12)
    with pytest.raises(ValueError, match="gives none"):
        DockingSimulator(replace(entrance, harbour=load_harbour()), 2)
    with pytest.raises(ConfigError, match="sea_heading_reference: did you mean 'berth'"):
        variant_phase("LP5", start={"sea_heading_reference": "berths"})


def test_start_offsets_in_the_berth_frame_turn_with_the_harbour(harbour):
    phase = variant_phase("LP2-eta", start={"offset_frame": "berth"})
    angle = 0.8
    moved = turned("trondheim", angle, (0.0, 0.0), "turned")
    here = DockingSimulator(phase, 200).sample_starts(np.random.default_rng(4), 200)
    there = DockingSimulator(replace(phase, harbour=moved), 200).sample_starts(np.random.default_rng(4), 200)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    same = np.all(np.isclose(here[0][:, :2] @ rotation.T, there[0][:, :2], atol=1e-6), axis=1)
    assert same.mean() > 0.95  # the same draws, turned (a redraw near a wall may differ by rounding)
    np.testing.assert_allclose(wrap_angle(there[0][same, 2] - here[0][same, 2]), angle, atol=1e-9)
