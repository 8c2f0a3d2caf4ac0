"""CMA-ES fine-tuning of an agent's actor (asvdock.rl.evolution)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from asvdock.agents.files import evolution_stages, load_agent
from asvdock.evaluation.progress import kept_agents
from asvdock.evaluation.rollout import evaluate
from asvdock.rl.evolution import (
    EVOLUTION_COLUMNS,
    EvolutionConfig,
    Scorer,
    current_episodes,
    evolve,
    get_vector,
    score,
    searched_parameters,
    set_vector,
)
from asvdock.sim.phase import load_phase

REPLAY_HEADER = "start_x,start_y,start_psi,start_u,start_v,start_r,target_x,target_y,target_psi,success\n"


@pytest.fixture
def replay_file(tmp_path):
    """A start file as an evaluation writes it: five LP3 starts near the quay, all failed."""
    path = tmp_path / "failed-starts.csv"
    starts = (
        "588.57,557.93,-0.436,0.063",
        "495.99,574.34,-0.362,0.056",
        "620.0,600.0,0.1,0.0",
        "560.0,620.0,0.3,0.5",
        "650.0,580.0,-0.2,0.2",
    )
    rows = [f"{start},0.0,0.0,700.0,640.0,0.0,False" for start in starts]
    path.write_text(REPLAY_HEADER + "\n".join(rows) + "\n")
    return str(path)


def test_searched_parameters_are_the_chosen_layers_and_bad_indices_are_refused():
    actor = load_agent("LP3").actor
    last = searched_parameters(actor, (2,))
    assert [p.shape for p in last] == [actor[4].weight.shape, actor[4].bias.shape]
    assert len(get_vector(searched_parameters(actor, (0, 1, 2)))) == sum(p.numel() for p in actor.parameters())
    with pytest.raises(ValueError, match="linear layers 0-2"):
        searched_parameters(actor, (3,))


def test_set_vector_changes_only_the_searched_layers():
    agent = load_agent("LP3")
    first_layer = agent.actor[0].weight.detach().clone()
    parameters = searched_parameters(agent.actor, (2,))
    vector = get_vector(parameters)
    set_vector(parameters, vector + 0.5)
    assert np.allclose(get_vector(parameters), vector + 0.5, atol=1e-6)
    assert torch.equal(agent.actor[0].weight, first_layer)


def test_score_is_success_less_contact_and_violation_plus_weighted_return_less_capped_error():
    records = evaluate(load_agent("LP1-eta"), "LP1-eta", episodes=4, seed=3).records
    records[0] = {**records[0], "success": False, "contact": True, "final_position_error_m": 7.0}
    result = score(records, return_weight=1e-3, error_weight=0.5)
    rates = result.summary
    expected = rates["success_rate"] - rates["contact_rate"] - rates["violation_rate"]
    expected += 1e-3 * np.mean([r["return"] for r in records])
    expected -= 0.5 * np.mean([1.0] + [r["final_position_error_m"] for r in records[1:]])
    assert result.value == pytest.approx(expected)
    assert rates["contact_rate"] == 0.25
    assert result.interactions == sum(r["steps"] for r in records)


def test_generation_starts_are_shared_within_a_generation_and_fresh_across_them(replay_file):
    scorer = Scorer(EvolutionConfig(agent="LP3", episodes=6, replay_file=replay_file, replay_episodes=4), "LP3")
    starts, targets = scorer.generation_starts(1)
    again, _ = scorer.generation_starts(1)
    other, _ = scorer.generation_starts(2)
    assert starts.shape == (10, 6) and targets.shape == (10, 3)
    assert np.array_equal(starts, again) and not np.array_equal(starts, other)
    replayed = {tuple(np.round(row, 6)) for row in scorer.replay[0]}
    assert all(tuple(np.round(row, 6)) in replayed for row in starts[6:])


def test_a_current_is_applied_to_every_scored_episode():
    current = (0.25, np.pi / 4)
    with_current = Scorer(EvolutionConfig(agent="LP4", episodes=3, current=current), "LP4")
    starts, targets = with_current.generation_starts(1)
    agent = load_agent("LP4")
    records = with_current(agent, starts, targets).summary
    expected = evaluate(agent, "LP4", starts=starts, targets=targets, current=current, chunk_size=3).summary
    calm = evaluate(agent, "LP4", starts=starts, targets=targets, chunk_size=3).summary
    assert records["final_position_error_m"] == expected["final_position_error_m"]
    assert records["final_position_error_m"] != calm["final_position_error_m"]


def test_a_current_share_runs_that_share_of_the_episodes_under_the_current():
    current = (0.25, np.pi / 4)
    mixed = Scorer(EvolutionConfig(agent="LP4", episodes=4, current=current, current_share=0.5), "LP4")
    starts, targets = mixed.generation_starts(1)
    agent = load_agent("LP4")
    errors = [r["final_position_error_m"] for r in evaluate_mixed(agent, starts, targets, current)]
    assert current_episodes(4, 0.5).tolist() == [False, True, False, True]
    assert mixed(agent, starts, targets).summary["final_position_error_m"]["median"] == pytest.approx(np.median(errors))


def evaluate_mixed(agent, starts, targets, current):
    calm = evaluate(agent, "LP4", starts=starts[::2], targets=targets[::2], chunk_size=2).records
    return (
        calm + evaluate(agent, "LP4", starts=starts[1::2], targets=targets[1::2], current=current, chunk_size=2).records
    )


def test_a_replay_file_without_failures_or_start_columns_is_refused(tmp_path):
    passed = tmp_path / "passed.csv"
    passed.write_text("episode,success,start_x\n0,True,1.0\n")
    with pytest.raises(ValueError, match="no failed episodes"):
        Scorer(EvolutionConfig(agent="LP3", replay_file=str(passed)), "LP3")
    columns = tmp_path / "columns.csv"
    columns.write_text("episode,success,start_x\n0,False,1.0\n")
    with pytest.raises(ValueError, match="lacks the column"):
        Scorer(EvolutionConfig(agent="LP3", replay_file=str(columns)), "LP3")


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"population": 3}, "population"),
        ({"sigma": 0.0}, "sigma"),
        ({"layers": (1, 1)}, "layers"),
        ({"current": (-0.1, 0.0)}, "speed must be zero or positive"),
        ({"current": (0.2, float("nan"))}, "current"),
        ({"current": (0.2, 0.0), "current_share": 1.5}, "current_share"),
        ({"current_share": 0.5}, "not given"),
    ],
)
def test_bad_settings_are_refused(settings, message):
    with pytest.raises(ValueError, match=message):
        EvolutionConfig(agent="LP1-eta", **settings).validate()


def test_evolve_writes_every_generation_and_its_mean_moves(tmp_path):
    config = EvolutionConfig(agent="LP1-eta", generations=2, population=4, sigma=0.05, layers=(2,), episodes=4)
    path = evolve(config, tmp_path / "run")
    with (tmp_path / "run" / "evolution.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == list(EVOLUTION_COLUMNS) and [int(r["generation"]) for r in rows] == [1, 2]
    kept = kept_agents(tmp_path / "run")  # so that `asvdock progress` evaluates them
    assert [interactions for interactions, _ in kept] == [int(r["interactions"]) for r in rows]
    evolved, start = load_agent(path), load_agent("LP1-eta")
    assert not torch.equal(evolved.actor[4].weight, start.actor[4].weight)
    assert torch.equal(evolved.actor[0].weight, start.actor[0].weight)
    lineage = evolved.metadata["evolution"]
    assert lineage["generation"] == 2 and lineage["interactions"] == int(rows[1]["interactions"])
    assert lineage["settings"]["layers"] == [2] and lineage["previous"] is None
    record = json.loads((tmp_path / "run" / "evolution.json").read_text())
    assert record["generation"] == 2 and record["dimension"] == sum(p.numel() for p in start.actor[4].parameters())
    scorer = Scorer(config, "LP1-eta")
    second = scorer(load_agent(kept[1][1]), *scorer.generation_starts(2))
    assert second.value == pytest.approx(float(rows[1]["score"]))
    with pytest.raises(FileExistsError):
        evolve(config, tmp_path / "run")
    again = evolve(
        EvolutionConfig(agent=str(path), generations=1, population=4, layers=(2,), episodes=2), tmp_path / "2"
    )
    assert load_agent(again).metadata["evolution"]["previous"] == lineage
    assert evolution_stages(load_agent(again).metadata)[1:] == [lineage] and evolution_stages(start.metadata) == []


def test_the_evolve_command_reports_bad_layers_clearly(tmp_path):
    from typer.testing import CliRunner

    from asvdock.cli import app

    result = CliRunner().invoke(app, ["evolve", "LP1-eta", "--out", str(tmp_path / "e"), "--layers", "0,7"])
    assert result.exit_code == 2 and "linear layers 0-2" in result.output
    assert not (tmp_path / "e").exists()
    result = CliRunner().invoke(app, ["evolve", "LP1-eta", "--out", str(tmp_path / "e"), "--layers", "last"])
    assert result.exit_code == 2 and "comma-separated layer indices" in result.output


GENERATED = Path(__file__).parents[2] / "examples" / "harbours" / "generated"
ANY_BERTH = {"target": {"berth": "any"}}


def harbour_scorer(episodes: int = 12, **settings) -> Scorer:
    config = EvolutionConfig(
        agent="LP4", episodes=episodes, harbours=str(GENERATED), phase_overrides=ANY_BERTH, **settings
    )
    config.validate()
    return Scorer(config, "LP4")


def test_with_a_harbour_set_the_starts_are_spread_over_its_harbours_and_shared_within_a_generation():
    scorer = harbour_scorer()
    starts, targets, places = scorer.generation_starts(1)
    again = scorer.generation_starts(1)
    other = scorer.generation_starts(2)
    assert starts.shape == (12, 6) and targets.shape == (12, 3) and places.shape == (12, 2)
    assert all(np.array_equal(a, b) for a, b in zip((starts, targets, places), again, strict=True))
    assert not np.array_equal(starts, other[0])
    assert sorted(h.name for h in scorer.harbours) == sorted(p.stem for p in GENERATED.glob("*.toml"))
    assert len(np.unique(places[:, 0])) >= 4  # 12 episodes over 6 harbours
    for (k, b), target in zip(places, targets, strict=True):  # each target at its own harbour's berth
        berth = scorer.harbours[k].berths[b].pose
        assert np.hypot(*(target[:2] - berth[:2])) < 100.0
    several_berths = [k for k, harbour in enumerate(scorer.harbours) if len(harbour.berths) > 1]
    _, _, many = harbour_scorer(60).generation_starts(3)
    assert len(np.unique(many[np.isin(many[:, 0], several_berths), 1])) > 1  # berth "any": drawn per episode


def test_with_a_harbour_set_each_episode_is_scored_in_its_own_harbour():
    """The mixed batch scores what each harbour's own evaluation of the same starts measures."""
    scorer = harbour_scorer(6)
    starts, targets, places = scorer.generation_starts(1)
    agent = load_agent("LP4")
    mixed = scorer(agent, starts, targets, places)
    records = []
    for k in np.unique(places[:, 0]):
        rows = places[:, 0] == k
        phase = load_phase("LP4", harbour=scorer.harbours[k], overrides=ANY_BERTH)
        options = {"starts": starts[rows], "targets": targets[rows], "chunk_size": int(rows.sum())}
        records += evaluate(agent, phase, **options).records
    alone = score(records, return_weight=1e-4)
    assert mixed.value == pytest.approx(alone.value)
    assert mixed.interactions == alone.interactions
    assert mixed.mean_return == pytest.approx(alone.mean_return)
    trondheim = evaluate(agent, "LP4", starts=starts, targets=targets, chunk_size=6).records
    assert score(trondheim, return_weight=1e-4).mean_return != pytest.approx(mixed.mean_return)  # not the phase's


def test_evolve_over_a_harbour_set_records_the_set(tmp_path):
    config = EvolutionConfig(
        agent="LP4",
        generations=1,
        population=4,
        layers=(2,),
        episodes=4,
        harbours=str(GENERATED),
        phase_overrides=ANY_BERTH,
    )
    evolve(config, tmp_path / "run")
    record = json.loads((tmp_path / "run" / "evolution.json").read_text())
    assert record["config"]["harbours"] == str(GENERATED) and record["config"]["phase_overrides"] == ANY_BERTH
    assert record["harbours"]["files"] == [p.name for p in sorted(GENERATED.glob("*.toml"), key=index_order)]
    assert record["harbours"]["families"] == {"convex": 2, "moored": 2, "piers": 2}
    with (tmp_path / "run" / "evolution.csv").open() as handle:
        row = next(csv.DictReader(handle))
    scorer = Scorer(config, "LP4")
    assert scorer(load_agent(tmp_path / "run" / "agent.safetensors"), *scorer.generation_starts(1)).value == (
        pytest.approx(float(row["score"]))
    )


def index_order(path: Path) -> int:
    return int(path.stem.rsplit("-", 1)[1])


@pytest.mark.parametrize(
    ("settings", "message"),
    [({"replay_file": "failed.csv"}, "name no harbour"), ({"episodes": 0}, "at least 1")],
)
def test_a_harbour_set_refuses_replayed_starts_and_no_episodes(settings, message):
    with pytest.raises(ValueError, match=message):
        EvolutionConfig(agent="LP4", harbours=str(GENERATED), **settings).validate()


def test_the_evolve_command_takes_a_harbour_set_and_names_a_bad_one(tmp_path):
    from typer.testing import CliRunner

    from asvdock.cli import app

    result = CliRunner().invoke(app, ["evolve", "LP4", "--out", str(tmp_path / "e"), "--harbours", str(tmp_path)])
    assert result.exit_code == 2 and "no index.csv" in result.output
    out = tmp_path / "ok"
    arguments = ["evolve", "LP4", "--out", str(out), "--harbours", str(GENERATED), "--berth", "any"]
    result = CliRunner().invoke(app, [*arguments, "--generations", "1", "--population", "4", "--episodes", "2"])
    assert result.exit_code == 0, result.output
    record = json.loads((out / "evolution.json").read_text())
    assert record["config"]["phase_overrides"] == ANY_BERTH and len(record["harbours"]["files"]) == 6
