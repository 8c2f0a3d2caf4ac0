"""Figures of the SHAP analyses (matplotlib, Agg), each saved as PNG and SVG.

Outputs in different units (kN, rad) are drawn in separate panels: the thesis
warns (4.5.3.1) that absolute SHAP values of different actions are not comparable.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np

from asvdock.explain.analysis import general_contribution, relative_contribution, share_per_output
from asvdock.explain.shapley import Explanation
from asvdock.util.files import atomic_output

STATE_LABELS = {
    "x_tilde": r"$\tilde{x}$",
    "y_tilde": r"$\tilde{y}$",
    "psi_tilde": r"$\tilde{\psi}$",
    "u": "$u$",
    "v": "$v$",
    "r": "$r$",
    "l": "$l$",
    "d_obs": r"$d_{obs}$",
    "psi_tilde_obs": r"$\tilde{\psi}_{obs}$",
    "h": "$h$",
    "f_a": "$f_a$",
    "f_a_dot": r"$\dot{f}_a$",
    "x_near": r"$\tilde{x}_{near}$",
    "y_near": r"$\tilde{y}_{near}$",
}
OUTPUT_LABELS = {"f1": "$f_1$", "f2": "$f_2$", "f3": "$f_3$", "a1": r"$\alpha_1$", "a2": r"$\alpha_2$"}


def save(fig: plt.Figure, path: str | Path) -> list[Path]:
    """Save ``fig`` as ``path`` .png and .svg; returns both paths and closes the figure."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for suffix in (".png", ".svg"):
        target = path.with_suffix(suffix)
        with atomic_output(target) as temporary:
            fig.savefig(temporary, dpi=130, bbox_inches="tight", format=suffix[1:])
        written.append(target)
    plt.close(fig)
    return written


def input_colours(count: int) -> list[tuple[float, ...]]:
    """One distinct colour per input: matplotlib's ten-colour cycle up to ten inputs, tab20 beyond (the
    cycle alone would draw the eleventh input, ``y_near`` of the near-field agents, in the first's blue)."""
    palette = plt.get_cmap("tab10" if count <= 10 else "tab20")
    return [palette(i) for i in range(count)]


def _labels(names, table) -> list[str]:
    return [table.get(n, n) for n in names]


def _unit_groups(explanation: Explanation) -> list[tuple[str, list[int]]]:
    groups: dict[str, list[int]] = {}
    for a, unit in enumerate(explanation.output_units):
        groups.setdefault(unit, []).append(a)
    return list(groups.items())


def plot_general_contribution(explanation: Explanation, title: str = "") -> plt.Figure:
    """Grouped bars of mean |SHAP| per state, one bar per action, one panel per unit (figs 4.19, 4.33, 4.41)."""
    table = general_contribution(explanation)
    groups = _unit_groups(explanation)
    fig, axes = plt.subplots(len(groups), 1, figsize=(9, 3.2 * len(groups)), squeeze=False)
    positions = np.arange(len(explanation.input_names))
    for ax, (unit, columns) in zip(axes[:, 0], groups, strict=True):
        width = 0.8 / len(columns)
        for i, a in enumerate(columns):
            ax.bar(
                positions + (i - (len(columns) - 1) / 2) * width,
                table[:, a],
                width,
                label=OUTPUT_LABELS.get(explanation.output_names[a], explanation.output_names[a]),
            )
        ax.set_xticks(positions, _labels(explanation.input_names, STATE_LABELS))
        ax.set_ylabel(f"mean |SHAP| [{unit}]" if unit else "mean |SHAP|")
        ax.legend(ncol=len(columns), fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    n = len(explanation.values)
    axes[0, 0].set_title(title or f"General contribution of states ({explanation.method} SHAP, {n} test states)")
    fig.tight_layout()
    return fig


def plot_episode(explanation: Explanation, relative: bool = False, time_step: float = 1.0) -> plt.Figure:
    """SHAP values (figs 4.34, D.7) or relative contributions (eq. 3.39, figs 4.35, 4.42) per action over time."""
    k = len(explanation.output_names)
    t = np.arange(len(explanation.values)) * time_step
    series = relative_contribution(explanation.values) if relative else explanation.values
    fig, axes = plt.subplots(k, 1, figsize=(10, 2.1 * k), sharex=True, squeeze=False)
    labels = _labels(explanation.input_names, STATE_LABELS)
    colours = input_colours(len(labels))
    for a, ax in enumerate(axes[:, 0]):
        if relative:
            ax.stackplot(t, series[:, :, a].T, labels=labels, colors=colours)
            ax.set_ylim(0, 1)
            ax.set_ylabel("relative")
        else:
            for j, label in enumerate(labels):
                ax.plot(t, series[:, j, a], lw=0.9, label=label, color=colours[j])
            unit = explanation.output_units[a]
            ax.set_ylabel(f"SHAP [{unit}]" if unit else "SHAP")
        name = explanation.output_names[a]
        ax.set_title(OUTPUT_LABELS.get(name, name), fontsize=9, loc="left")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(ncol=len(labels), fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 1.6))
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    return fig


def plot_fidelity(explanation: Explanation, policy_outputs: np.ndarray | None = None, over_time: bool = False):
    """Explanation model ``phi_0 + sum phi`` against the policy per action (appendix D, figs D.1-D.6).

    ``over_time`` draws both as time series (an episode) instead of a scatter.
    """
    target = explanation.outputs if policy_outputs is None else policy_outputs
    model = explanation.reconstruction
    k = len(explanation.output_names)
    fig, axes = plt.subplots(1, k, figsize=(3.0 * k, 3.0), squeeze=False)
    for a, ax in enumerate(axes[0]):
        rmse = float(np.sqrt(np.mean((model[:, a] - target[:, a]) ** 2)))
        name, unit = explanation.output_names[a], explanation.output_units[a]
        if over_time:
            ax.plot(target[:, a], lw=1.2, label="policy")
            ax.plot(model[:, a], lw=0.8, ls="--", label="explanation")
            ax.set_xlabel("time [s]")
        else:
            low, high = min(target[:, a].min(), model[:, a].min()), max(target[:, a].max(), model[:, a].max())
            ax.plot([low, high], [low, high], color="grey", lw=0.8)
            ax.scatter(target[:, a], model[:, a], s=5, alpha=0.6)
            ax.set_xlabel(f"policy [{unit}]" if unit else "policy")
            ax.set_ylabel("explanation")
        ax.set_title(f"{OUTPUT_LABELS.get(name, name)}  RMSE {rmse:.3g} {unit}", fontsize=9)
        ax.grid(alpha=0.3)
    if over_time:
        axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"Explanation model vs policy ({explanation.method} SHAP)", fontsize=10)
    fig.tight_layout()
    return fig


def plot_comparison(tables: dict[str, np.ndarray], input_names, output_names) -> plt.Figure:
    """Per-action shares of the general contribution of two (or more) agents side by side (fig 4.19 a/b)."""
    fig, axes = plt.subplots(1, len(tables), figsize=(6.5 * len(tables), 3.6), sharey=True, squeeze=False)
    positions = np.arange(len(input_names))
    width = 0.8 / len(output_names)
    for ax, (label, table) in zip(axes[0], tables.items(), strict=True):
        share = share_per_output(table)
        for a, name in enumerate(output_names):
            ax.bar(
                positions + (a - (len(output_names) - 1) / 2) * width,
                share[:, a],
                width,
                label=OUTPUT_LABELS.get(name, name),
            )
        ax.set_xticks(positions, _labels(input_names, STATE_LABELS))
        ax.set_title(label, fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    axes[0, 0].set_ylabel("share of mean |SHAP| per action")
    axes[0, 0].legend(ncol=len(output_names), fontsize=8)
    fig.tight_layout()
    return fig
