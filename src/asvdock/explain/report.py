"""One call per analysis: explain an agent on the thesis's test states and along one episode, write the results.

Files written to ``out`` (all optional parts named in the returned summary):

* ``general_contribution.{csv,png,svg}`` - mean |SHAP| per state and action (figs 4.19, 4.33, 4.41);
* ``test_shap.csv`` - per test state and action: policy output, phi_0 and every phi_j;
* ``fidelity_test.{png,svg}`` - explanation model vs policy (appendix D);
* ``episode_shap.csv``, ``episode_shap.*``, ``episode_relative.*``, ``fidelity_episode.*`` - the same
  along one docking episode (figs 4.34, 4.35, D.7; eq. 3.39);
* ``episode_contributions.gif`` - (optional) the relative contributions beside the moving vessel;
* ``comparison.{csv,png,svg}`` - two agents' per-action shares side by side (4.2.4);
* ``summary.json`` - settings, timings, RMSE per action, efficiency error.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from asvdock.explain.analysis import fidelity, general_contribution, quay_side, relative_contribution, side_asymmetry
from asvdock.explain.figures import plot_comparison, plot_episode, plot_fidelity, plot_general_contribution, save
from asvdock.explain.policy import PolicyFunction, policy_from_agent
from asvdock.explain.shapley import METHODS, Background, Explanation, explain
from asvdock.explain.states import Controller, background_and_test, run_episode
from asvdock.sim.phase import Phase, load_phase, observing
from asvdock.util.files import atomic_output, write_text_atomically


@dataclass
class Subject:
    """What is explained: the policy function, the controller that drives episodes, the phase and a label."""

    policy: PolicyFunction
    controller: Controller
    phase: Phase
    label: str


def agent_subject(agent_or_path, phase: str | Phase | None = None, output: str = "physical") -> Subject:
    """A :class:`Subject` from an agent file / bundled name (via ``asvdock.agents.files.load_agent``) or agent object.

    Without ``phase`` the agent's ``evaluation_phase`` is used (its own phase if it has none).
    """
    agent, label = agent_or_path, type(agent_or_path).__name__
    if isinstance(agent_or_path, str | Path):
        from asvdock.agents.files import load_agent

        agent = load_agent(agent_or_path)
        path = Path(agent_or_path)
        label = path.parent.name if path.stem == "agent" and path.parent.name else path.stem
    if not isinstance(phase, Phase):
        # an agent trained on a variant (LP4-precise) is explained on the thesis phase it is evaluated on
        phase = load_phase(phase or getattr(agent, "evaluation_phase", agent.phase))
    phase = observing(phase, getattr(agent, "observation_names", None))
    policy = policy_from_agent(agent, phase, output)
    return Subject(policy, lambda obs: agent.act(obs, deterministic=True), phase, label)


def explain_with(subject: Subject, x: np.ndarray, background: Background, method: str, nsamples="auto"):
    """Explain ``x``; the kernel method takes ``nsamples``."""
    options = {"nsamples": nsamples} if method == "kernel" else {}
    return explain(subject.policy, x, background, method, **options)


def run(
    subject: Subject,
    out: str | Path | None = None,
    method: str = "exact",
    episode_start: np.ndarray | None = None,
    episode_steps: int | None = None,
    total: int = 2000,
    test_size: int | None = None,
    background_size: int | None = 100,
    summary: str = "kmeans",
    source: str = "valid",
    nsamples="auto",
    seed: int = 0,
    animate_every: int | None = None,
) -> dict:
    """Analyses (a)-(c): general contribution on the test states and, with ``episode_start``, one episode.

    Returns the summary (also written to ``out/summary.json`` when ``out`` is given). With
    ``animate_every`` the episode's relative contributions are also drawn beside the vessel,
    one frame every so many steps (``episode_contributions.gif``).
    """
    _check_method(method)
    rng = np.random.default_rng(seed)
    started = time.perf_counter()
    sets = background_and_test(
        subject.phase,
        rng,
        total=total,
        test_size=test_size,
        background_size=background_size,
        summary=summary,
        source=source,
        controller=subject.controller,
    )
    result: dict = {
        "subject": subject.label,
        "phase": subject.phase.name,
        "method": method,
        "states": {"source": source, "total": total, "test": len(sets.test.observations)},
        "background": {"rows": len(sets.background), "summary": summary},
        "outputs": dict(zip(subject.policy.output_names, subject.policy.output_units, strict=True)),
    }
    test = explain_with(subject, sets.test.observations, sets.background, method, nsamples)
    result["test"] = _describe(test, subject.policy(sets.test.observations))
    result["general_contribution"] = _table_dict(general_contribution(test), test)
    episode = None
    if episode_start is not None:
        episode = run_episode(subject.controller, subject.phase, episode_start, episode_steps)
        along = explain_with(subject, episode.observations, sets.background, method, nsamples)
        result["episode"] = {
            "start_state": [float(v) for v in np.asarray(episode_start, float)],
            "steps": len(episode.observations),
            "contact": episode.contact,
            "final_eta": [float(v) for v in episode.eta[-1]],
            **_describe(along, subject.policy(episode.observations)),
        }
    result["seconds_total"] = time.perf_counter() - started
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        write_table(out / "general_contribution.csv", general_contribution(test), test)
        write_values(out / "test_shap.csv", test)
        save(
            plot_general_contribution(test, f"{subject.label}: general contribution ({method} SHAP)"),
            out / "general_contribution",
        )
        save(plot_fidelity(test, subject.policy(sets.test.observations)), out / "fidelity_test")
        if episode is not None:
            write_values(out / "episode_shap.csv", along, relative=True)
            save(plot_episode(along), out / "episode_shap")
            save(plot_episode(along, relative=True), out / "episode_relative")
            save(plot_fidelity(along, subject.policy(episode.observations), over_time=True), out / "fidelity_episode")
            if animate_every:
                from asvdock.explain.overlay import write_contribution_gif

                gif = out / "episode_contributions.gif"
                write_contribution_gif(episode, along, subject.phase.harbour, gif, animate_every)
        write_text_atomically(out / "summary.json", json.dumps(result, indent=2))
    return result


def compare(
    first: Subject,
    second: Subject,
    out: str | Path | None = None,
    method: str = "exact",
    total: int = 2000,
    test_size: int | None = None,
    background_size: int | None = 100,
    summary: str = "kmeans",
    nsamples="auto",
    seed: int = 0,
) -> dict:
    """Analysis (d), thesis 4.2.4: two agents on the same background and test states of ``first``'s phase.

    For each agent: the general contribution over all test states and separately over the test
    states whose berth has the quay on port and on starboard (:func:`quay_side`), and the
    per-state difference of shares between the two azimuths (:func:`side_asymmetry`).
    """
    _check_method(method)
    if first.policy.input_names != second.policy.input_names:
        raise ValueError("the two agents observe different states; they cannot share background states")
    rng = np.random.default_rng(seed)
    sets = background_and_test(
        first.phase, rng, total=total, test_size=test_size, background_size=background_size, summary=summary
    )
    sides = quay_side(first.phase, sets.test.targets)
    tables, result = {}, {"method": method, "phase": first.phase.name, "agents": {}}
    rows = []
    for subject in (first, second):
        explanation = explain_with(subject, sets.test.observations, sets.background, method, nsamples)
        entry = {"all": general_contribution(explanation)}
        for side in ("port", "starboard"):
            chosen = sides == side
            if chosen.any():
                entry[f"quay on {side}"] = np.abs(explanation.values[chosen]).mean(axis=0)
        tables[subject.label] = entry["all"]
        asymmetry = side_asymmetry(entry["all"], explanation.output_names)
        result["agents"][subject.label] = {
            "seconds": explanation.seconds,
            "asymmetry": {
                key: dict(zip(explanation.input_names, map(float, v), strict=True)) for key, v in asymmetry.items()
            },
            **{key: _table_dict(table, explanation) for key, table in entry.items()},
        }
        for key, table in entry.items():
            for j, state in enumerate(explanation.input_names):
                rows.append([subject.label, key, state, *map(float, table[j])])
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        with atomic_output(out / "comparison.csv") as temporary, temporary.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(["agent", "test_states", "state", *first.policy.output_names])
            writer.writerows(rows)
        save(plot_comparison(tables, first.policy.input_names, first.policy.output_names), out / "comparison")
        write_text_atomically(out / "comparison.json", json.dumps(result, indent=2))
    return result


def _check_method(method: str) -> None:
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got '{method}'")


def _describe(explanation: Explanation, policy_outputs: np.ndarray) -> dict:
    """Timing, cost and fidelity of one explanation (efficiency error = |phi_0 + sum phi - f(x)|)."""
    efficiency = np.abs(explanation.reconstruction - policy_outputs)
    return {
        "states": len(explanation.values),
        "seconds": explanation.seconds,
        **{key: value for key, value in explanation.info.items() if isinstance(value, int | float | str)},
        "expected_value": dict(zip(explanation.output_names, map(float, explanation.base_values[0]), strict=True)),
        "fidelity": fidelity(explanation, policy_outputs),
        "max_efficiency_error": float(efficiency.max()),
    }


def _table_dict(table: np.ndarray, explanation: Explanation) -> dict:
    return {
        state: dict(zip(explanation.output_names, map(float, table[j]), strict=True))
        for j, state in enumerate(explanation.input_names)
    }


def write_table(path: Path, table: np.ndarray, explanation: Explanation) -> None:
    """CSV: one row per state, one column per output (header ``name [unit]``)."""
    with atomic_output(path) as temporary, temporary.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            [
                "state",
                *(
                    f"{n} [{u}]" if u else n
                    for n, u in zip(explanation.output_names, explanation.output_units, strict=True)
                ),
            ]
        )
        for j, state in enumerate(explanation.input_names):
            writer.writerow([state, *(f"{v:.9g}" for v in table[j])])


def write_values(path: Path, explanation: Explanation, relative: bool = False) -> None:
    """CSV: one row per (state index, output): policy output, phi_0, phi per state (and eq. 3.39 shares)."""
    names = explanation.input_names
    shares = relative_contribution(explanation.values) if relative else None
    with atomic_output(path) as temporary, temporary.open("w", newline="") as handle:
        writer = csv.writer(handle)
        header = ["index", "output", "policy", "expected_value", *(f"phi_{n}" for n in names)]
        if relative:
            header += [f"rc_{n}" for n in names]
        writer.writerow(header)
        for i in range(len(explanation.values)):
            for a, output in enumerate(explanation.output_names):
                row = [i, output, f"{explanation.outputs[i, a]:.9g}", f"{explanation.base_values[i, a]:.9g}"]
                row += [f"{v:.9g}" for v in explanation.values[i, :, a]]
                if shares is not None:
                    row += [f"{v:.6f}" for v in shares[i, :, a]]
                writer.writerow(row)
