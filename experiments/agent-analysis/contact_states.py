"""How an agent's contacts happen: the hull vertex that touches, and how it moves, one step before.

    asvdock evaluate LP3 --episodes 500 --seed 1 --out /tmp/lp3
    python experiments/agent-analysis/contact_states.py LP3 /tmp/lp3/metrics.csv

Replays the agent (deterministic, as the evaluation) from the start of every episode of the
``metrics.csv`` that ended in contact, on the evaluation's phase and current (``--phase``,
``--current SPEED DIRECTION`` [m/s, degrees towards], as ``asvdock evaluate``). At the last step
before the contact it takes the safety-hull vertex closest to a docking-area edge and prints the
ship's surge u and sway v [m/s], where that vertex is (bow, stern or side, by its body-frame x), its
gap [m], the ship's heading relative to that edge [deg] and the vertex's speed towards the edge
[m/s], split into the part of the ship's translation and the part of its yaw rate (r x the vertex's
lever arm), and how many seconds before that the safety hull had spent within 2 m of an edge. At the
contact itself it names the edge crossed ("quay": the edge beside the berth, ``Scene.quay_lines``) and
the fastest speed at which a vertex beyond it moves on (what ``Phase.fender_speed`` tests), and whether
the hull itself (not only the safety hull) is across an edge. With ``--fender-speed V`` it replays with
fenders on the quay (``asvdock evaluate --fender-speed V``), so that a contact is the crash that ended an
episode, perhaps after a rest on the fenders. Then counts the contacts by vertex, and those on the quay
at no more than 0.1 m/s. Used in experiments/history/results-2026-12-20.md.
"""

from __future__ import annotations

import numpy as np
from replays import metric_rows, replay_parser, replay_setup

from asvdock.evaluation.rollout import evaluate, with_fenders
from asvdock.evaluation.starts import recorded_starts
from asvdock.model.geometry import body_to_world
from asvdock.sim.simulator import DockingSimulator

CLOSE = 2.0
"""[m] Clearance below which a step counts as close to an edge."""


def main() -> None:
    parser = replay_parser(__doc__)
    parser.add_argument("--fender-speed", type=float, help="fenders on the quay, as asvdock evaluate [m/s]")
    args = parser.parse_args()
    rows = metric_rows(args.metrics, lambda row: row["contact"] == "True")
    if not rows:
        parser.error(f"{args.metrics} has no episode that ended in contact")
    agent, phase, current = replay_setup(args)
    phase = with_fenders(phase, args.fender_speed)
    starts, targets = recorded_starts(rows)
    run = evaluate(agent, phase, starts=starts, targets=targets, current=current, keep=len(rows))
    scene = DockingSimulator(phase, 1, current=current).scene
    counts = {"bow": 0, "side": 0, "stern": 0}
    slow_on_quay = 0
    columns = ("episode", "contact [s]", "u, v [m/s]", "vertex", "gap [m]", "heading to edge [deg]")
    columns += ("towards: translation + yaw [m/s]", "s within 2 m", "edge", "closing then [m/s]", "hull across")
    print(" | ".join(columns))
    for row, trajectory in zip(rows, run.trajectories, strict=True):
        before = max(int(np.argmax(trajectory.l > 0.5)) - 1, 0)
        eta, nu = trajectory.eta[before], trajectory.nu[before].astype(float)
        line, vertex, gap = closest_vertex(scene, eta)
        translation, yaw = vertex_speed_towards(scene, eta, nu, line, vertex)
        where = vertex_kind(scene, vertex)
        counts[where] += 1
        normal = scene.lines_A[line] / np.linalg.norm(scene.lines_A[line])
        edge_heading = np.arctan2(-normal[0], normal[1])  # the edge's direction, the area on its left
        relative = np.rad2deg(np.angle(np.exp(1j * (eta[2] - edge_heading))))
        close = int((trajectory.d_obs[:before] < CLOSE).sum())
        at_contact = trajectory.eta[before + 1]
        edge, closing = crossed_edge(scene, at_contact, trajectory.nu[before + 1].astype(float))
        slow_on_quay += edge == "quay" and closing <= 0.1
        hull_across = not phase.harbour.docking_area.contains(body_to_world(scene.vessel.hull, at_contact[None]))[0]
        print(
            f"{row['episode']} | {before + 1} | {nu[0]:.2f}, {nu[1]:.2f} | {where} | {gap:.2f} | {relative:.0f} | "
            f"{translation:.2f} + {yaw:.2f} | {close} | {edge} | {closing:.3f} | {'yes' if hull_across else 'no'}"
        )
    print(", ".join(f"{count} at the {kind}" for kind, count in counts.items()))
    print(f"{slow_on_quay} of {len(rows)} on the quay at no more than 0.1 m/s")


def closest_vertex(scene, eta: np.ndarray) -> tuple[int, int, float]:
    """(docking-area line, safety-hull vertex, signed gap [m]) of the vertex closest to an edge."""
    features = np.array([1.0, eta[0], eta[1], np.cos(eta[2]), np.sin(eta[2])])
    distances = features @ scene.distance_map[:, : scene.area_rows]
    row = int(np.argmin(distances))
    return row // scene.vertices, row % scene.vertices, float(distances[row])


def vertex_speed_towards(scene, eta, nu, line: int, vertex: int) -> tuple[float, float]:
    """Speed [m/s] of ``vertex`` towards the outside of ``line``: from the translation, and from yaw."""
    normal = scene.lines_A[line] / np.linalg.norm(scene.lines_A[line])
    lever_x, lever_y = scene.hull_x[vertex], scene.hull_y[vertex]
    cos, sin = np.cos(eta[2]), np.sin(eta[2])

    def towards(body_x: float, body_y: float) -> float:
        return float(normal @ [cos * body_x - sin * body_y, sin * body_x + cos * body_y])

    return towards(nu[0], nu[1]), towards(-nu[2] * lever_y, nu[2] * lever_x)


def crossed_edge(scene, eta: np.ndarray, nu: np.ndarray) -> tuple[str, float]:
    """At a contact: the edge the deepest safety-hull vertex is beyond ("quay" or "edge J"), and the
    fastest speed [m/s] at which a vertex beyond that edge moves further out."""
    features = np.array([1.0, eta[0], eta[1], np.cos(eta[2]), np.sin(eta[2])])
    distances = (features @ scene.distance_map[:, : scene.area_rows]).reshape(-1, scene.vertices)
    line = int(np.argmin(distances.min(axis=1)))
    beyond = np.flatnonzero(distances[line] < 0.0)
    closing = max(sum(vertex_speed_towards(scene, eta, nu, line, int(vertex))) for vertex in beyond)
    return ("quay" if line in scene.quay_lines else f"edge {line}"), closing


def vertex_kind(scene, vertex: int) -> str:
    """``bow`` or ``stern`` for the vertices at the ends of the hull (a third of its length), else ``side``."""
    x, reach = scene.hull_x[vertex], np.abs(scene.hull_x).max()
    return "bow" if x > reach / 3 else "stern" if x < -reach / 3 else "side"


if __name__ == "__main__":
    main()
