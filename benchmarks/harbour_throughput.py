"""Vessel-steps per second with many harbours in one batch, and the cost of a harbour's edges (issue 29).

Steps ``DockingVectorEnv`` (LP4, random actions drawn in advance, same-step autoreset included) with

* one harbour: Trondheim (the thesis's convex harbour, the vectorised kernel), and the non-convex
  ``basin`` (the general per-vessel kernel);
* the batch spread over 64 different harbours with as many edges as ``basin`` (``basin`` turned and
  shifted, each vessel drawing its harbour per episode), against ``basin`` alone;
* ``basin`` with 0, 8, 16, 32 buoys (square obstacles, 4 edges each) added in its approach area:
  the slope of CPU time per vessel-step against the number of edges is the cost per extra edge.

numpy is pinned to one thread and the clock is this process's CPU time, so the figures are per core
and fair on a shared machine::

    python benchmarks/harbour_throughput.py
    python benchmarks/harbour_throughput.py --size 4096 --seconds 2 --repeats 7
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_variable] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from asvdock.envs import DockingVectorEnv  # noqa: E402
from asvdock.model.harbour import Harbour, harbour_from_table, resolve_harbour_path  # noqa: E402
from asvdock.util.config import read_toml  # noqa: E402

ACTION_POOL = 64
BUOY_COUNTS = (0, 8, 16, 32)


def basin_table() -> dict:
    """The bundled ``basin`` harbour file as a table."""
    return read_toml(resolve_harbour_path("basin"))


def moved(table: dict, angle: float, shift: tuple[float, float], name: str) -> Harbour:
    """The harbour of ``table`` turned by ``angle`` [rad] about the origin and shifted by ``shift`` [m]."""
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])

    def move(points) -> list:
        return (np.asarray(points, dtype=float) @ rotation.T + shift).tolist()

    table = dict(table, name=name)
    table["water"] = {"vertices": move(table["water"]["vertices"])}
    table["speed_zone"] = dict(table["speed_zone"], vertices=move(table["speed_zone"]["vertices"]))
    table["obstacles"] = [dict(o, vertices=move(o["vertices"])) for o in table["obstacles"]]
    table["berths"] = [dict(b, pose=[*move([b["pose"][:2]])[0], b["pose"][2] + angle]) for b in table["berths"]]
    table["entrance"] = {"heading": table["entrance"]["heading"] + angle}
    return harbour_from_table(table, name)


def with_buoys(table: dict, count: int) -> Harbour:
    """``basin`` with ``count`` 4 m square buoys on a grid in its approach area (4 edges each)."""
    buoys = [
        {"name": f"buoy-{i}", "vertices": [[x - 2, y - 2], [x + 2, y - 2], [x + 2, y + 2], [x - 2, y + 2]]}
        for i, (x, y) in enumerate((60.0 + 50.0 * (i // 8), 100.0 + 100.0 * (i % 8)) for i in range(count))
    ]
    return harbour_from_table(dict(table, name=f"basin+{count}", obstacles=[*table["obstacles"], *buoys]), "buoys")


def rate(harbour: Harbour | list[Harbour] | str, n: int, seconds: float, seed: int) -> float:
    """Vessel-steps/s (CPU time) of LP4 with n vessels in ``harbour`` (or spread over a list)."""
    env = DockingVectorEnv(num_envs=n, phase="LP4", harbour=harbour)
    actions = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(ACTION_POOL, n, 5)).astype(np.float32)
    env.reset(seed=seed)
    for i in range(3):
        env.step(actions[i])
    calls, start = 0, time.process_time()
    while time.process_time() - start < seconds:
        for _ in range(8):
            env.step(actions[calls % ACTION_POOL])
            calls += 1
    elapsed = time.process_time() - start
    env.close()
    return calls * n / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", type=int, default=1024, help="batch size N")
    parser.add_argument("--harbours", type=int, default=64, help="different harbours in the mixed batch")
    parser.add_argument("--seconds", type=float, default=1.0, help="measuring time per cell [s] (CPU)")
    parser.add_argument("--repeats", type=int, default=5, help="rounds over all cells; each cell's best is reported")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    table = basin_table()
    many = [
        moved(table, angle, (1000.0 * k, -500.0 * k), f"basin-{k}")
        for k, angle in enumerate(np.linspace(0.0, 2 * np.pi, args.harbours, endpoint=False))
    ]
    cells = {"trondheim": "trondheim", "basin": "basin", "many": many}
    cells.update({count: with_buoys(table, count) for count in BUOY_COUNTS})
    best = dict.fromkeys(cells, 0.0)
    for _ in range(args.repeats):  # rounds over every cell, so that each sees the machine alike
        for key, harbour in cells.items():
            best[key] = max(best[key], rate(harbour, args.size, args.seconds, args.seed))
    land, zone = len(many[0].land_segments), len(many[0].speed_zone.segments)
    print(
        f"LP4, N = {args.size}, vessel-steps/s (CPU clock, 1 thread), best of {args.repeats} x {args.seconds} s; "
        f"numpy {np.__version__}, Python {platform.python_version()}, {platform.processor() or platform.machine()}\n"
    )
    print("| harbours | land + zone edges each | vessel-steps/s | ratio |")
    print("|---|---:|---:|---:|")
    print(f"| trondheim (convex, thesis kernel) | 5 + 5 | {best['trondheim']:,.0f} | |")
    print(f"| basin | {land} + {zone} | {best['basin']:,.0f} | 1.00 |")
    ratio = best["many"] / best["basin"]
    print(f"| {args.harbours} turned basins, drawn per episode | {land} + {zone} | {best['many']:,.0f} | {ratio:.2f} |")
    print("\n| buoys | land edges | vessel-steps/s | CPU time per vessel-step [ns] |")
    print("|---:|---:|---:|---:|")
    edges = [len(cells[count].land_segments) for count in BUOY_COUNTS]
    costs = [1e9 / best[count] for count in BUOY_COUNTS]
    for count, edge, cost in zip(BUOY_COUNTS, edges, costs, strict=True):
        print(f"| {count} | {edge} | {best[count]:,.0f} | {cost:.0f} |")
    slope = np.polyfit(edges, costs, 1)[0]
    print(f"\ncost per extra land edge: {slope:.1f} ns per vessel-step (least-squares slope)")


if __name__ == "__main__":
    main()
