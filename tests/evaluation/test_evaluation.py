"""Evaluation: metrics on hand-built trajectories, batched rollouts, thesis starts, files and the CLI."""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest
from typer.testing import CliRunner

from asvdock.agents.controllers import constant_controller
from asvdock.cli import app
from asvdock.envs import DockingEnv
from asvdock.evaluation.metrics import SuccessCriteria, Trajectory, episode_metrics, summarise, wilson_interval
from asvdock.evaluation.rollout import evaluate, evaluate_thesis_starts
from asvdock.evaluation.starts import closest_targets, read_starts_file, recorded_starts, thesis_starts
from asvdock.sim.phase import load_phase, replay_states
from asvdock.util.config import ConfigError

TARGET = np.array([700.0, 529.5, -np.pi / 27])


def make_trajectory(steps: int = 300, offset: float = 0.0, heading: float = 0.0, **fields) -> Trajectory:
    """A vessel holding still ``offset`` m north of the target with heading error ``heading`` [rad]."""
    eta = np.tile(TARGET + np.array([offset, 0.0, heading]), (steps + 1, 1))
    values = {
        "eta": eta,
        "nu": np.zeros((steps + 1, 3)),
        "target": TARGET.copy(),
        "action": np.zeros((steps, 5)),
        "reward": np.ones(steps),
        "l": np.zeros(steps + 1),
        "h": np.ones(steps + 1),
        "d_obs": np.full(steps + 1, 5.0),
    }
    values.update(fields)
    return Trajectory(**values)


# ----------------------------------------------------------------------------- metrics, hand-built
def test_known_final_error_fails_and_small_error_succeeds():
    far = episode_metrics(make_trajectory(offset=2.0, heading=0.1))
    assert far["final_position_error_m"] == pytest.approx(2.0)
    assert far["final_heading_error_rad"] == pytest.approx(0.1)
    assert not far["success"]
    assert math.isnan(far["time_to_berth_s"])
    near = episode_metrics(make_trajectory(offset=0.5, heading=0.01))
    assert near["success"]
    assert near["time_to_berth_s"] == 0.0
    assert near["return"] == pytest.approx(300.0)
    assert near["min_clearance_m"] == pytest.approx(5.0)


def test_final_errors_are_means_over_the_last_100_s():
    trajectory = make_trajectory(steps=400, offset=0.0)
    trajectory.eta[:301, 0] += 10.0  # 10 m off until t = 300 s, on target for the last 100 s
    record = episode_metrics(trajectory)
    assert record["final_position_error_m"] == pytest.approx(0.0)
    assert record["time_to_berth_s"] == 301.0
    assert record["mean_d_d_m"] == pytest.approx(10.0 * 301 / 401)
    longer = episode_metrics(trajectory, SuccessCriteria(final_window_s=200.0))
    assert longer["final_position_error_m"] == pytest.approx(10.0 * 100 / 200)


def test_known_contact_gives_its_time_and_speed():
    l = np.zeros(301)  # noqa: E741
    l[50:] = 1.0
    nu = np.zeros((301, 3))
    nu[50] = [0.3, 0.4, 0.0]
    record = episode_metrics(make_trajectory(l=l, nu=nu))
    assert record["contact"] and not record["success"]
    assert record["contact_time_s"] == 50.0
    assert record["contact_speed_m_s"] == pytest.approx(0.5)


def test_known_speed_violation_counts_seconds_inside_the_harbour_only():
    nu = np.zeros((301, 3))
    nu[10:40, 0] = 3.0  # 30 s above 2.5 m/s ...
    h = np.ones(301)
    h[30:40] = 0.0  # ... of which 10 s outside the harbour
    record = episode_metrics(make_trajectory(nu=nu, h=h))
    assert record["speed_violation_s"] == pytest.approx(20.0)
    assert not record["success"]
    tolerant = episode_metrics(make_trajectory(nu=nu, h=h), SuccessCriteria(max_violation_s=20.0))
    assert tolerant["success"]


def test_actuator_rates_and_thrust_energy():
    action = np.zeros((300, 5))
    action[:, 0] = np.where(np.arange(300) % 2, 85.0, 0.0)  # |Δf1| / 170 = 0.5 every step
    action[:, 1] = -20.0
    action[:, 2] = 10.0
    action[:, 3] = np.where(np.arange(300) % 2, np.pi / 2, 0.0)  # |Δa1| / pi = 0.5 every step
    record = episode_metrics(make_trajectory(action=action))
    assert record["mean_f_rate"] == pytest.approx(0.5 / 3)
    assert record["mean_alpha_rate"] == pytest.approx(0.5 / 2)
    assert record["thrust_energy_kNs"] == pytest.approx(150 * 85.0 + 300 * 30.0)
    azimuths_only = episode_metrics(make_trajectory(action=action, controlled=("f1", "f2", "a1", "a2")))
    assert azimuths_only["mean_f_rate"] == pytest.approx(0.5 / 2)


def test_position_only_ignores_the_heading():
    record = episode_metrics(make_trajectory(offset=0.3, heading=1.0, position_only=True))
    assert record["success"]
    assert record["time_to_berth_s"] == 0.0


def test_summary_gives_wilson_interval_medians_and_percentiles():
    records = [episode_metrics(make_trajectory(offset=o)) for o in (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 2.0, 3.0)]
    summary = summarise(records)
    assert summary["successes"] == 8 and summary["success_rate"] == 0.8
    low, high = summary["success_ci95"]
    assert low == pytest.approx(0.4902, abs=1e-4) and high == pytest.approx(0.9433, abs=1e-4)
    assert summary["final_position_error_m"]["median"] == pytest.approx(0.55)
    assert summary["final_position_error_m"]["p95"] == pytest.approx(2.55)
    assert summary["contact_speed_m_s"]["defined"] == 0
    assert wilson_interval(0, 10)[0] == 0.0


# ----------------------------------------------------------------------------- rollouts
def test_same_seed_gives_same_metrics_and_another_seed_other_starts():
    controller = constant_controller([0.3, 0.3, 0.0, 0.1, -0.1])
    first = evaluate(controller, "LP4", episodes=6, seed=3, max_steps=60)
    again = evaluate(controller, "LP4", episodes=6, seed=3, max_steps=60)
    other = evaluate(controller, "LP4", episodes=6, seed=4, max_steps=60)
    assert first.records == again.records
    assert [r["start_x"] for r in first.records] != [r["start_x"] for r in other.records]


def push_to_closest_land(obs: np.ndarray) -> np.ndarray:
    """Full thrust towards the closest obstacle (the quay, mostly): the body bearing is -psi~_obs."""
    bearing = -obs[:, 8]
    ahead = np.abs(bearing) <= np.pi / 2
    angle = np.where(ahead, bearing, np.angle(np.exp(1j * (bearing + np.pi))))
    action = np.zeros((len(obs), 5))
    action[:, 0] = action[:, 1] = np.where(ahead, 1.0, -1.0)
    action[:, 2] = np.sign(np.sin(bearing))
    action[:, 3] = action[:, 4] = np.clip(angle / (np.pi / 2), -1.0, 1.0)
    return action


def test_pushing_into_the_quay_gives_100_percent_contact_and_recording_stops_there():
    result = evaluate(push_to_closest_land, "LP4", episodes=24, seed=0, keep=24)
    assert result.summary["contact_rate"] == 1.0
    assert result.summary["success_rate"] == 0.0
    for trajectory, record in zip(result.trajectories, result.records, strict=True):
        assert trajectory.l[-1] == 1.0 and not trajectory.l[:-1].any()
        assert record["contact_time_s"] == trajectory.steps
        assert record["contact_speed_m_s"] > 0


def test_batched_rollout_matches_the_single_environment():
    controller = constant_controller([0.5, 0.2, -0.3, 0.2, -0.4])
    start = [850.0, 600.0, 0.3, -0.2, 0.0, 0.0]
    result = evaluate(controller, "LP4", starts=[start, start], max_steps=80, keep=1)
    env = DockingEnv("LP4")
    env.reset(seed=0, options={"state": start, "target": result.trajectories[0].target})
    total = 0.0
    for _ in range(80):
        _, reward, terminated, _, info = env.step(np.array([0.5, 0.2, -0.3, 0.2, -0.4], dtype=np.float32))
        total += reward
        assert not terminated
    np.testing.assert_allclose(result.trajectories[0].eta[-1], info["eta"], atol=1e-3)
    assert result.records[0]["return"] == pytest.approx(total, rel=1e-4)
    assert result.records[0] | {"episode": 1} == result.records[1]


def test_chunks_give_every_episode(monkeypatch):
    result = evaluate(constant_controller([0, 0, 0, 0, 0]), "LP1-eta", episodes=7, chunk_size=3, max_steps=5)
    assert [r["episode"] for r in result.records] == list(range(7))
    assert all(r["steps"] == 5 for r in result.records)


def test_steady_state_compensation_shifts_the_observed_target():
    seen = []

    def spy(obs):
        seen.append(obs.copy())
        return np.zeros((len(obs), 5))

    start = [[800.0, 600.0, 0.0, 0.0, 0.0, 0.0]]
    raw = evaluate(spy, "LP4", starts=start, max_steps=2)
    raw_obs = seen[0]
    seen.clear()
    evaluate(spy, "LP4", starts=start, max_steps=2, sse=True)
    np.testing.assert_allclose(seen[0][0, :2], raw_obs[0, :2] * (1 + np.array([1e-4, 1e-5])), rtol=1e-5)
    assert raw.settings["sse"] is False


def test_closest_targets_choose_the_quay_side_by_heading():
    phase = load_phase("LP4")
    targets = closest_targets(phase, np.array([[632, 688, 2.40, 0.05, 0, 0], [966, 542, -0.583, -0.35, 0, 0]]))
    assert targets[0, 2] == pytest.approx(np.pi - np.pi / 27)
    assert targets[1, 2] == pytest.approx(-np.pi / 27)


# ----------------------------------------------------------------------------- thesis starts
def test_thesis_starts_are_deduplicated_with_their_current_and_length():
    lp4 = thesis_starts("LP4")
    assert len(lp4) == 15  # table 4.6: 5 starts x 2 currents, figure 4.32: 1, table 4.8: 4
    assert sum(s.current[0] > 0 for s in lp4) == 6
    assert all(s.duration_s == 1500 for s in lp4)
    lp5 = thesis_starts("LP5")
    assert len(lp5) == 6 and all(s.duration_s == 2000 for s in lp5)
    with pytest.raises(ConfigError, match="no thesis test starts for phase 'LP9'"):
        thesis_starts("LP9")


def test_evaluate_thesis_starts_uses_each_rows_current():
    result = evaluate_thesis_starts(constant_controller([0, 0, 0, 0, 0]), "LP4", max_steps=20, keep=15)
    assert len(result.records) == 15
    currents = [r["current_speed_m_s"] for r in result.records]
    assert currents.count(0.25) == 6 and currents.count(0.0) == 9
    assert result.records[0]["thesis_tables"] == "4.6"
    assert result.records[0]["start_x"] == pytest.approx(312.183)
    assert len(result.trajectories) == 15


# ----------------------------------------------------------------------------- files and CLI
def test_metrics_files_are_written_without_nan(tmp_path):
    result = evaluate(constant_controller([0, 0, 0, 0, 0]), "LP4", episodes=3, max_steps=10)
    json_path, csv_path = result.write(tmp_path)
    data = json.loads(json_path.read_text())
    assert len(data["episodes"]) == 3 and data["summary"]["episodes"] == 3
    assert data["episodes"][0]["time_to_berth_s"] is None
    lines = csv_path.read_text().splitlines()
    assert len(lines) == 4 and lines[0].startswith("episode,phase,steps")


def test_failed_starts_file_holds_the_failed_episodes_as_replay_states(tmp_path):
    result = evaluate(constant_controller([0, 0, 0, 0, 0]), "LP4", episodes=4, max_steps=10)
    result.records[1]["success"] = True  # a 10 s episode never docks: pretend one did
    path = result.write_failed_starts(tmp_path / "starts" / "failed.csv")
    states = replay_states(path)
    kept = [r for r in result.records if not r["success"]]
    assert len(states) == 3
    np.testing.assert_allclose(states[:, 0], [r["start_x"] for r in kept])
    np.testing.assert_allclose(states[:, 3], [r["start_u"] for r in kept])


def test_a_starts_file_gives_every_row_or_only_the_failed_ones(tmp_path):
    result = evaluate(constant_controller([0, 0, 0, 0, 0]), "LP4", episodes=4, max_steps=10)
    result.records[2]["success"] = True
    _, metrics = result.write(tmp_path)
    starts, targets = read_starts_file(metrics)
    np.testing.assert_allclose(starts[:, 1], [r["start_y"] for r in result.records])
    np.testing.assert_allclose(targets[:, 2], [r["target_psi"] for r in result.records])
    failed, _ = read_starts_file(metrics, failed_only=True)
    np.testing.assert_allclose(failed[:, 1], [r["start_y"] for r in result.records if not r["success"]])


def test_a_starts_file_without_rows_or_columns_is_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="starts file: no file"):
        read_starts_file(tmp_path / "none.csv")
    empty = tmp_path / "empty.csv"
    empty.write_text("episode,start_x\n")
    with pytest.raises(ValueError, match="no rows to run"):
        read_starts_file(empty)
    columns = tmp_path / "columns.csv"
    columns.write_text("episode,start_x\n0,1.0\n")
    with pytest.raises(ValueError, match="lacks the column 'start_y'"):
        read_starts_file(columns, role="--starts-file")
    numbers = tmp_path / "numbers.csv"
    header = "start_x,start_y,start_psi,start_u,start_v,start_r,target_x,target_y,target_psi"
    numbers.write_text(f"{header}\n1,2,3,4,5,six,7,8,9\n")
    with pytest.raises(ValueError, match=r"numbers\.csv"):
        read_starts_file(numbers)


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    (tmp_path / "my_controllers.py").write_text(
        "import numpy as np\n\ndef ahead(obs):\n    return np.tile([0.2, 0.2, 0.0, 0.0, 0.0], (len(obs), 1))\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    return "my_controllers:ahead"


def test_cli_evaluate_writes_metrics_and_prints_a_table(tmp_path, user_module):
    out = tmp_path / "eval"
    result = CliRunner().invoke(
        app,
        ["evaluate", user_module, "--phase", "LP4", "--episodes", "4", "--max-steps", "30", "--out", str(out)],
    )
    assert result.exit_code == 0, result.output
    assert "success rate" in result.output
    data = json.loads((out / "metrics.json").read_text())
    assert data["summary"]["episodes"] == 4 and data["settings"]["max_steps"] == 30
    assert (out / "metrics.csv").exists()


def test_cli_evaluate_writes_the_failed_starts_on_request(tmp_path, user_module):
    out, failed = tmp_path / "eval", tmp_path / "failed.csv"
    args = ["evaluate", user_module, "--phase", "LP4", "--episodes", "3", "--max-steps", "20", "--out", str(out)]
    result = CliRunner().invoke(app, [*args, "--failed-starts", str(failed)])
    assert result.exit_code == 0, result.output
    assert f"wrote {failed}" in result.output
    assert len(replay_states(failed)) == 3  # nothing docks in 20 s


def test_cli_evaluate_runs_the_starts_of_a_file(tmp_path, user_module):
    first, again = tmp_path / "first", tmp_path / "again"
    args = ["evaluate", user_module, "--phase", "LP4", "--max-steps", "5"]
    assert CliRunner().invoke(app, [*args, "--episodes", "3", "--seed", "4", "--out", str(first)]).exit_code == 0
    metrics = first / "metrics.csv"
    result = CliRunner().invoke(app, [*args, "--starts-file", str(metrics), "--out", str(again)])
    assert result.exit_code == 0, result.output
    before, after = (json.loads((d / "metrics.json").read_text())["episodes"] for d in (first, again))
    assert [e["start_x"] for e in after] == pytest.approx([e["start_x"] for e in before])
    assert [e["final_x_m"] for e in after] == pytest.approx([e["final_x_m"] for e in before])
    both = CliRunner().invoke(app, [*args, "--starts-file", str(metrics), "--thesis-states"])
    assert both.exit_code == 2 and "give one" in both.output
    missing = CliRunner().invoke(app, [*args, "--starts-file", str(tmp_path / "none.csv")])
    assert missing.exit_code == 2 and "--starts-file: no file" in missing.output


def test_cli_evaluate_thesis_states_with_current(tmp_path, user_module):
    out = tmp_path / "eval"
    args = ["evaluate", user_module, "--phase", "LP5", "--thesis-states", "--max-steps", "10", "--out", str(out)]
    result = CliRunner().invoke(app, [*args, "--current", "0.25", "45"])
    assert result.exit_code == 0, result.output
    episodes = json.loads((out / "metrics.json").read_text())["episodes"]
    assert len(episodes) == 6
    assert all(e["current_direction_rad"] == pytest.approx(np.pi / 4) for e in episodes)


def test_cli_evaluate_with_fenders_records_them_and_refuses_a_negative_speed(tmp_path, user_module):
    out = tmp_path / "eval"
    args = ["evaluate", user_module, "--phase", "LP2-eta", "--episodes", "2", "--max-steps", "5", "--out", str(out)]
    result = CliRunner().invoke(app, [*args, "--fender-speed", "0.1"])
    assert result.exit_code == 0, result.output
    assert "episodes resting on the fenders" in result.output
    data = json.loads((out / "metrics.json").read_text())
    assert data["settings"]["fender_speed"] == 0.1 and "fender_touch_s" in data["episodes"][0]
    refused = CliRunner().invoke(app, [*args, "--fender-speed", "-1", "--overwrite"])
    assert refused.exit_code == 2 and "fender_speed must be zero or positive" in refused.output


def test_cli_evaluate_refuses_to_replace_an_earlier_result_unless_asked(tmp_path, user_module):
    out = tmp_path / "eval"
    args = ["evaluate", user_module, "--phase", "LP2-eta", "--episodes", "2", "--max-steps", "5", "--out", str(out)]
    assert CliRunner().invoke(app, args).exit_code == 0
    before = (out / "metrics.csv").read_bytes()
    again = CliRunner().invoke(app, [*args, "--seed", "1"])
    assert again.exit_code == 2 and "already holds metrics.csv, metrics.json" in again.output
    assert ("--overwrite" in again.output and again.exception is None) or isinstance(again.exception, SystemExit)
    assert (out / "metrics.csv").read_bytes() == before
    replaced = CliRunner().invoke(app, [*args, "--seed", "1", "--overwrite"])
    assert replaced.exit_code == 0 and (out / "metrics.csv").read_bytes() != before


def test_cli_evaluate_checks_its_output_folder_before_any_work(tmp_path, user_module):
    blocked = tmp_path / "a-file"
    blocked.write_text("not a folder")
    args = ["evaluate", user_module, "--phase", "LP2-eta", "--episodes", "2", "--max-steps", "5"]
    result = CliRunner().invoke(app, [*args, "--out", str(blocked)])
    assert result.exit_code == 2 and "exists and is not a folder" in result.output
    read_only = tmp_path / "read-only"
    read_only.mkdir()
    read_only.chmod(0o500)
    try:
        result = CliRunner().invoke(app, [*args, "--out", str(read_only / "eval")])
        if os.geteuid() != 0:  # root writes anywhere
            assert result.exit_code == 2 and "cannot write there" in result.output
    finally:
        read_only.chmod(0o700)


def test_cli_evaluate_reports_a_bad_controller_clearly(tmp_path):
    result = CliRunner().invoke(app, ["evaluate", "no_such_module_xyz:act", "--phase", "LP4", "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "cannot import module 'no_such_module_xyz'" in result.output


def test_cli_dock_with_a_user_controller_writes_figures_and_animation(tmp_path, user_module):
    out = tmp_path / "dock"
    result = CliRunner().invoke(app, ["dock", "--controller", user_module, "--steps", "40", "--out", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("trajectory.png", "trajectory.svg", "states.png", "thrusters.png", "rewards.png", "dock.gif"):
        assert (out / name).stat().st_size > 1000, name
    record = json.loads((out / "metrics.json").read_text())["episodes"][0]
    assert record["start_x"] == 317.0 and record["start_u"] == 3.0 and record["steps"] == 40


def test_fender_touch_seconds_count_the_steps_resting_on_the_fenders():
    fender = np.zeros(301)
    fender[10:25] = 1.0
    record = episode_metrics(make_trajectory(fender=fender))
    assert record["fender_touch_s"] == pytest.approx(15.0)
    assert record["success"]  # a fender touch is not a contact
    assert episode_metrics(make_trajectory())["fender_touch_s"] == 0.0
    summary = summarise([record, episode_metrics(make_trajectory())])
    assert summary["fender_touch_rate"] == pytest.approx(0.5)


def test_evaluate_refuses_a_negative_fender_speed_and_records_the_one_used():
    with pytest.raises(ValueError, match="fender_speed"):
        evaluate("classical", "LP2-eta", episodes=1, max_steps=2, fender_speed=-0.1)
    result = evaluate("classical", "LP2-eta", episodes=1, max_steps=2, fender_speed=0.1)
    assert result.settings["fender_speed"] == 0.1
    assert evaluate("classical", "LP2-eta", episodes=1, max_steps=2).settings["fender_speed"] == 0.0


def test_recorded_starts_run_the_same_episodes_again():
    first = evaluate("classical", "LP4", episodes=3, seed=5, max_steps=40)
    starts, targets = recorded_starts(first.records)
    assert starts.shape == (3, 6) and targets.shape == (3, 3)
    again = evaluate("classical", "LP4", starts=starts, targets=targets, max_steps=40)
    for before, after in zip(first.records, again.records, strict=True):
        assert after["return"] == pytest.approx(before["return"])
        assert after["final_x_m"] == pytest.approx(before["final_x_m"])


def test_cli_evaluate_under_wind_and_waves_records_them_and_is_seeded(tmp_path, user_module):
    args = ["evaluate", user_module, "--phase", "LP4", "--episodes", "3", "--max-steps", "40"]
    args += ["--wind", "10", "90", "--gust", "2", "--waves", "1", "8", "90"]
    first = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "a")])
    again = CliRunner().invoke(app, [*args, "--out", str(tmp_path / "b")])
    calm = CliRunner().invoke(
        app,
        [
            "evaluate",
            user_module,
            "--phase",
            "LP4",
            "--episodes",
            "3",
            "--max-steps",
            "40",
            "--out",
            str(tmp_path / "c"),
        ],
    )
    assert first.exit_code == again.exit_code == calm.exit_code == 0, first.output
    settings = json.loads((tmp_path / "a" / "metrics.json").read_text())["settings"]["disturbances"]
    assert settings["wind_speed"] == 10.0 and settings["wind_direction"] == pytest.approx(np.pi / 2)
    assert settings["wave_height"] == 1.0 and settings["gust_sigma"] == 2.0
    assert (tmp_path / "a" / "metrics.csv").read_bytes() == (tmp_path / "b" / "metrics.csv").read_bytes()
    assert (tmp_path / "a" / "metrics.csv").read_bytes() != (tmp_path / "c" / "metrics.csv").read_bytes()
