"""Agent files: safetensors + JSON, validated on load, never executed."""

from __future__ import annotations

import json
from itertools import pairwise

import numpy as np
import pytest
import torch

from asvdock.agents.files import (
    Agent,
    AgentFileError,
    bundled_agents,
    load_agent,
    portable_reference,
    write_agent_file,
)
from asvdock.sim.phase import load_phase, observing


def _agent_file(path, phase="LP4", output="linear", sizes=(9, 16, 16, 5)):
    generator = torch.Generator().manual_seed(0)
    tensors = {}
    for index, (n_in, n_out) in enumerate(pairwise(sizes)):
        tensors[f"actor.{2 * index}.weight"] = torch.randn(n_out, n_in, generator=generator)
        tensors[f"actor.{2 * index}.bias"] = torch.randn(n_out, generator=generator)
    tensors["obs_mean"] = torch.randn(sizes[0], dtype=torch.float64, generator=generator)
    tensors["obs_var"] = torch.rand(sizes[0], dtype=torch.float64, generator=generator) + 0.5
    tensors["log_std"] = torch.zeros(sizes[-1])
    names = load_phase(phase).observation_names
    metadata = {
        "phase": phase,
        "algorithm": "ppo",
        "observation_names": list(names),
        "action_names": list(load_phase(phase).actions),
        "actor": {"sizes": list(sizes), "activation": "tanh", "output": output},
        "normalisation": {"clip_obs": 10.0, "epsilon": 1e-8},
    }
    return write_agent_file(path, tensors, metadata), tensors


@pytest.mark.parametrize(
    ("recorded", "kept"),
    [
        ("/home/someone/runs/lp4-precise", "lp4-precise"),
        ("configs/experiments/lp5-speeding-starts.csv", "lp5-speeding-starts.csv"),
        ("/work/exp/evolve/lp2-a-pool/agent.safetensors", "lp2-a-pool"),
        ("exp/evolve/lp3/agents/step-000602347833.safetensors", "lp3:step-000602347833"),
        ("C:\\runs\\lp3\\agent.safetensors", "lp3"),
        ("LP4-v3", "LP4-v3"),
    ],
)
def test_paths_in_agent_metadata_keep_only_their_run_or_file_name(recorded, kept):
    assert portable_reference(recorded) == kept


def test_a_written_agent_file_keeps_no_folder_of_the_machine(tmp_path):
    path, tensors = _agent_file(tmp_path / "a.safetensors")
    metadata = load_agent(path).metadata
    metadata["config"] = {
        "init_from": str(tmp_path / "runs" / "lp4"),
        "phase_overrides": {"start": {"replay_file": str(tmp_path / "s.csv")}},
    }
    metadata["evolution"] = {"settings": {"agent": str(tmp_path / "e" / "agent.safetensors")}, "previous": None}
    written = load_agent(write_agent_file(tmp_path / "b.safetensors", tensors, metadata)).metadata
    assert written["config"] == {"init_from": "lp4", "phase_overrides": {"start": {"replay_file": "s.csv"}}}
    assert written["evolution"]["settings"]["agent"] == "e"


def _strings(value):
    if isinstance(value, dict):
        return [s for item in value.values() for s in _strings(item)]
    if isinstance(value, list):
        return [s for item in value for s in _strings(item)]
    return [value] if isinstance(value, str) else []


@pytest.mark.parametrize("name", sorted(bundled_agents()))
def test_shipped_agent_metadata_holds_no_machine_path(name):
    metadata = load_agent(name).metadata
    assert not [s for s in _strings(metadata) if "/" in s or "\\" in s]


def test_act_applies_normalisation_clipping_and_the_network(tmp_path):
    path, tensors = _agent_file(tmp_path / "a.safetensors")
    agent = load_agent(path)
    obs = np.random.default_rng(0).normal(0, 50, size=(7, 9))
    normalised = np.clip((obs - tensors["obs_mean"].numpy()) / np.sqrt(tensors["obs_var"].numpy() + 1e-8), -10, 10)
    x = torch.as_tensor(normalised, dtype=torch.float32)
    x = torch.tanh(x @ tensors["actor.0.weight"].T + tensors["actor.0.bias"])
    x = torch.tanh(x @ tensors["actor.2.weight"].T + tensors["actor.2.bias"])
    expected = (x @ tensors["actor.4.weight"].T + tensors["actor.4.bias"]).numpy()
    np.testing.assert_allclose(agent.raw_action(obs), expected, rtol=1e-5, atol=1e-5)
    actions = agent.act(obs)
    assert actions.shape == (7, 5)
    np.testing.assert_allclose(actions, np.clip(expected, -1, 1), rtol=1e-5, atol=1e-5)
    assert agent.phase == "LP4" and agent.observation_dim == 9 and agent.action_dim == 5


def test_save_round_trip_gives_identical_actions(tmp_path):
    path, _ = _agent_file(tmp_path / "a.safetensors")
    agent = load_agent(path)
    again = load_agent(agent.save(tmp_path / "b.safetensors"))
    obs = np.random.default_rng(1).normal(0, 10, size=(5, 9))
    np.testing.assert_array_equal(agent.act(obs), again.act(obs))


def test_wrong_observation_shape_is_a_clear_error(tmp_path):
    agent = load_agent(_agent_file(tmp_path / "a.safetensors")[0])
    with pytest.raises(ValueError, match=r"shape \(N, 9\)"):
        agent.act(np.zeros((3, 10)))
    assert load_agent("LP4").act(np.zeros((3, 9))).shape == (3, 5)  # a near-field agent derives its inputs
    with pytest.raises(ValueError, match=r"shape \(N, 11\).* or LP4's \(N, 9\)"):
        load_agent("LP4").act(np.zeros((3, 10)))


def test_truncated_file_is_rejected(tmp_path):
    path, _ = _agent_file(tmp_path / "a.safetensors")
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(AgentFileError, match="truncated or corrupted"):
        load_agent(path)


def test_garbage_file_is_rejected(tmp_path):
    path = tmp_path / "junk.safetensors"
    path.write_bytes(b"\x80\x04\x95 this is a pickle, not an agent")
    with pytest.raises(AgentFileError):
        load_agent(path)


def test_tampered_weights_fail_the_checksum(tmp_path):
    path, _ = _agent_file(tmp_path / "a.safetensors")
    data = bytearray(path.read_bytes())
    data[-5] ^= 0xFF  # a byte of the last tensor
    path.write_bytes(bytes(data))
    with pytest.raises(AgentFileError, match="checksum"):
        load_agent(path)


def test_tampered_metadata_is_rejected(tmp_path):
    path, tensors = _agent_file(tmp_path / "a.safetensors")
    from safetensors.torch import save_file

    save_file(tensors, str(path), metadata={"asvdock": json.dumps({"phase": "LP4"})})
    with pytest.raises(AgentFileError, match="missing"):
        load_agent(path)


def _rewritten(path, tmp_path, metadata=None, tensors=None):
    """The agent file at ``path`` rewritten with changed metadata or tensors (digest kept consistent)."""
    from safetensors import safe_open
    from safetensors.torch import load_file, save_file

    from asvdock.agents.files import tensor_digest

    with safe_open(str(path), "pt") as handle:
        header = json.loads(handle.metadata()["asvdock"])
    weights = load_file(str(path)) if tensors is None else tensors
    header = {**header, **(metadata or {}), "tensor_sha256": tensor_digest(weights)}
    header = {k: v for k, v in header.items() if v is not DROP}
    target = tmp_path / "changed.safetensors"
    save_file(weights, str(target), metadata={"asvdock": json.dumps(header)})
    return target


DROP = object()


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"evaluate_on": "/etc/passwd"}, "metadata: evaluate_on: '/etc/passwd' is not a bundled phase"),
        ({"evaluate_on": "LP9"}, "evaluate_on: .*'LP9' is not a bundled phase"),
        ({"phase": "../phases/LP4.toml"}, "phase: .*is a path"),
        ({"action_names": ["a2", "a1", "f3", "f2", "f1"]}, r"action_names: .*in that order"),
        ({"observation_names": ["x_tilde"] * 9}, "observation_names: .*repeat"),
        ({"observation_names": ["x_tildee", *load_phase("LP4").observation_names[1:]]}, "did you mean 'x_tilde'"),
        ({"normalisation": {"clip_obs": -10.0, "epsilon": 1e-8}}, r"normalisation.clip_obs: must be more than 0"),
        ({"normalisation": {"clip_obs": 10.0, "epsilon": 0.0}}, r"normalisation.epsilon: must be more than 0"),
        ({"normalisation": {"clip_obs": 10.0}}, "missing field 'epsilon'"),
        ({"algorithm": "a2c"}, "algorithm: "),
        ({"format_version": 2}, "format asvdock-agent v2; this asvdock reads asvdock-agent v1"),
        ({"format": DROP}, "missing field 'format'"),
        ({"trained_steps": "lots"}, "trained_steps: "),
        ({"actor": {"sizes": [9, 16, 16, 5], "activation": "gelu", "output": "linear"}}, "actor.activation: "),
        ({"surprise": 1}, "surprise: unknown field"),
    ],
)
def test_untrusted_metadata_is_refused_with_the_field_named(tmp_path, change, message):
    path, _ = _agent_file(tmp_path / "a.safetensors")
    with pytest.raises(AgentFileError, match=message):
        load_agent(_rewritten(path, tmp_path, metadata=change))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.update({"obs_mean": torch.full_like(t["obs_mean"], float("nan"))}), "NaN or infinity"),
        (lambda t: t.update({"actor.0.bias": torch.full_like(t["actor.0.bias"], float("inf"))}), "NaN or infinity"),
        (lambda t: t.update({"actor.0.weight": torch.zeros(16, 8)}), "has shape"),
        (lambda t: t.pop("actor.2.bias"), "tensor 'actor.2.bias' is missing"),
        (lambda t: t.update({"extra": torch.zeros(1)}), "unexpected tensors"),
        (lambda t: t.update({"obs_var": -torch.ones_like(t["obs_var"])}), "obs_var has negative entries"),
    ],
)
def test_bad_weights_are_refused(tmp_path, edit, message):
    path, tensors = _agent_file(tmp_path / "a.safetensors")
    tensors = dict(tensors)
    edit(tensors)
    with pytest.raises(AgentFileError, match=message):
        load_agent(_rewritten(path, tmp_path, tensors=tensors))


def test_layout_not_matching_the_names_is_rejected(tmp_path):
    with pytest.raises(AgentFileError, match="network maps"):
        load_agent(_agent_file(tmp_path / "a.safetensors", phase="LP5", sizes=(9, 8, 5))[0])


def test_phase_mismatch_is_reported(tmp_path):
    path, _ = _agent_file(tmp_path / "a.safetensors")
    with pytest.raises(AgentFileError, match="trained for phase LP4, not LP5"):
        load_agent(path, phase="LP5")
    agent = load_agent(path)
    with pytest.raises(AgentFileError, match="observes"):
        agent.check_phase(load_phase("LP5").observation_names, 5)


def test_missing_agent_names_the_shipped_ones():
    with pytest.raises(AgentFileError, match="no shipped agent 'no-such-agent': shipped: LP1-a-v1"):
        load_agent("no-such-agent")
    with pytest.raises(AgentFileError, match="no shipped agent 'LP5-v9': did you mean 'LP5-v4'"):
        load_agent("LP5-v9")
    with pytest.raises(AgentFileError, match=r"'LP4-precise' left the package .* experiments/retired-agents/LP4-v1"):
        load_agent("LP4-precise")


def test_agent_class_is_rebuilt_without_executing_file_content(tmp_path):
    path, _ = _agent_file(tmp_path / "a.safetensors")
    agent = load_agent(path)
    assert isinstance(agent, Agent)
    assert all(isinstance(m, torch.nn.Linear | torch.nn.Tanh) for m in agent.actor)


@pytest.mark.parametrize("name", sorted(bundled_agents()))
def test_bundled_agent_fits_the_phase_it_is_evaluated_on(name):
    agent = load_agent(name)
    phase = observing(load_phase(agent.evaluation_phase), agent.observation_names)
    agent.check_phase(phase.observation_names, len(phase.actions))
    assert agent.action_names == tuple(phase.actions)
