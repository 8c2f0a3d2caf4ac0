"""Speed and error of the SHAP methods (issue 6): exact enumeration vs shap's Kernel and Deep explainers.

Exact interventional Shapley values of a policy network with a physical-action head
(saturation and affine map, 5 outputs) for ``--tests`` test states against ``--background``
background states, for inputs d = 9..11 whose every state varies (the worst case: no null
players). Networks: the fast preset's 64-64 tanh actor and the thesis's 400-400 ReLU actor.
The 400-400 runs use ``--large-tests`` states and the time is scaled to ``--tests``
(the cost is linear in the test states); scaled rows are marked.

Then, on the LP4 valid-set states of table 3.7 (a random background of ``--background``
states, equal weights, so DeepExplainer gets the same 100 rows) with a 64-64 network, the
kernel and deep methods are timed and compared with the exact values (max |phi - phi_exact|,
RMSE of the explanation model against the policy).

    python benchmarks/explain_speed.py                 # everything (a few minutes on 2 busy cores)
    python benchmarks/explain_speed.py --sizes 64 --dims 11 --skip-methods
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np
import torch
from torch import nn

from asvdock.explain import analysis, states
from asvdock.explain.policy import from_module, physical_head, policy_from_actor
from asvdock.explain.shapley import deep_shap, exact_shap, kernel_shap
from asvdock.sim.phase import load_phase


def actor(d: int, width: int, activation: type[nn.Module], k: int = 5, seed: int = 0) -> nn.Sequential:
    torch.manual_seed(seed)
    return nn.Sequential(nn.Linear(d, width), activation(), nn.Linear(width, width), activation(), nn.Linear(width, k))


def time_exact(d: int, width: int, tests: int, background: int, rng: np.random.Generator) -> dict:
    activation = nn.Tanh if width <= 64 else nn.ReLU
    phase = load_phase("LP4")
    module = nn.Sequential(*actor(d, width, activation), *physical_head(phase)).float().eval()
    policy = from_module(module, [f"s{j}" for j in range(d)], phase.actions, ["kN"] * 3 + ["rad"] * 2)
    x, bg = rng.normal(size=(tests, d)), rng.normal(size=(background, d))
    cpu = time.process_time()
    explanation = exact_shap(policy, x, bg)
    cpu = time.process_time() - cpu
    return {
        "d": d,
        "network": f"{width}-{width} {activation.__name__.lower()}",
        "test_states": tests,
        "background": background,
        "policy_evaluations": explanation.info["policy_evaluations"],
        "seconds": explanation.seconds,
        "cpu_seconds": cpu,
        "max_efficiency_error": float(np.abs(explanation.reconstruction - policy(x)).max()),
    }


def compare_methods(
    tests: int, kernel_tests: int, deep_tests: int, background: int, rng: np.random.Generator
) -> list[dict]:
    phase = load_phase("LP4")
    sets = states.background_and_test(
        phase, rng, total=2000, test_size=tests, background_size=background, summary="sample"
    )
    pool = sets.pool.observations
    policy = policy_from_actor(
        actor(9, 64, nn.Tanh, seed=1), phase, pool.mean(axis=0), pool.std(axis=0) + 1e-8, clip_obs=10.0
    )
    x = sets.test.observations
    exact = exact_shap(policy, x, sets.background)
    runs = [("exact", exact), ("deep", deep_shap(policy, x[:deep_tests], sets.background))]
    for nsamples in ("auto", 100):
        runs.append((f"kernel nsamples={nsamples}", kernel_shap(policy, x[:kernel_tests], sets.background, nsamples)))
    rows = []
    for name, explanation in runs:
        n = len(explanation.values)
        truth = exact.values[:n]
        rows.append(
            {
                "method": name,
                "phase": "LP4 valid set (l constant: 8 varying states)",
                "network": "64-64 tanh + physical head",
                "test_states": n,
                "background": len(sets.background),
                "seconds": explanation.seconds,
                "seconds_per_400_states": explanation.seconds * 400 / n,
                "max_abs_phi_error_vs_exact": {
                    o: float(np.abs(explanation.values[:, :, a] - truth[:, :, a]).max())
                    for a, o in enumerate(explanation.output_names)
                },
                "rmse_vs_policy": {o: v["rmse"] for o, v in analysis.fidelity(explanation, policy(x[:n])).items()},
            }
        )
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tests", type=int, default=400)
    parser.add_argument("--background", type=int, default=100)
    parser.add_argument("--dims", type=int, nargs="+", default=[9, 10, 11])
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 400])
    parser.add_argument("--large-tests", type=int, default=8, help="test states timed for 400-400 (then scaled)")
    parser.add_argument("--kernel-tests", type=int, default=20)
    parser.add_argument("--deep-tests", type=int, default=100)
    parser.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's choice)")
    parser.add_argument("--skip-methods", action="store_true")
    parser.add_argument("--out", default=None, help="write the JSON here too")
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    rng = np.random.default_rng(0)
    result = {
        "machine": {
            "cpu_count": os.cpu_count(),
            "torch_threads": torch.get_num_threads(),
            "load_average_at_start": os.getloadavg(),
            "python": platform.python_version(),
            "torch": torch.__version__,
        },
        "exact": [],
    }
    for width in args.sizes:
        for d in args.dims:
            tests = args.tests if width <= 64 else min(args.tests, args.large_tests)
            row = time_exact(d, width, tests, args.background, rng)
            if tests != args.tests:
                row["seconds_scaled_to_tests"] = row["seconds"] * args.tests / tests
                row["cpu_seconds_scaled_to_tests"] = row["cpu_seconds"] * args.tests / tests
                row["scaled_from"] = tests
            result["exact"].append(row)
            print(json.dumps(row), flush=True)
    if not args.skip_methods:
        result["methods"] = compare_methods(args.tests, args.kernel_tests, args.deep_tests, args.background, rng)
        for row in result["methods"]:
            print(json.dumps(row), flush=True)
    result["machine"]["load_average_at_end"] = os.getloadavg()
    if args.out:
        with open(args.out, "w") as handle:
            json.dump(result, handle, indent=2)


if __name__ == "__main__":
    main()
