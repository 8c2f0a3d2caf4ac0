"""Explaining docking policies with Shapley values (issue 6; thesis 2.4, 3.5, 4.2.4, 4.5.3, 4.6.3, appendix D).

Python API::

    from asvdock.explain import agent_subject, run
    summary = run(agent_subject("LP4"), out="explain-LP4", method="exact",
                  episode_start=[330, 760, 0.759, 0.5, 0, 0])

Lower level: :func:`exact_shap`, :func:`kernel_shap`, :func:`deep_shap` on any
:class:`PolicyFunction` (:func:`from_callable`, :func:`from_module`,
:func:`policy_from_agent`), states from :func:`background_and_test`, readings
in :mod:`asvdock.explain.analysis` and figures in :mod:`asvdock.explain.figures`.
"""

from asvdock.explain.analysis import fidelity, general_contribution, relative_contribution, side_asymmetry
from asvdock.explain.policy import PolicyFunction, from_callable, from_module, policy_from_actor, policy_from_agent
from asvdock.explain.report import Subject, agent_subject, compare, run
from asvdock.explain.shapley import METHODS, Background, Explanation, deep_shap, exact_shap, explain, kernel_shap
from asvdock.explain.states import background_and_test, run_episode, summarise, valid_states

__all__ = [
    "METHODS",
    "Background",
    "Explanation",
    "PolicyFunction",
    "Subject",
    "agent_subject",
    "background_and_test",
    "compare",
    "deep_shap",
    "exact_shap",
    "explain",
    "fidelity",
    "from_callable",
    "from_module",
    "general_contribution",
    "kernel_shap",
    "policy_from_actor",
    "policy_from_agent",
    "relative_contribution",
    "run",
    "run_episode",
    "side_asymmetry",
    "summarise",
    "valid_states",
]
