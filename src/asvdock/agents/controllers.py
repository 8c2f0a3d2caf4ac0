"""Controllers for evaluation: resolving a CONTROLLER string and one batched interface for every kind.

``asvdock evaluate CONTROLLER`` and :func:`asvdock.evaluation.rollout.evaluate` accept

* an agent file (``path/to/agent``) or a bundled agent's name (``"LP5"``), loaded with
  :func:`asvdock.agents.files.load_agent` (safetensors + JSON, never pickle);
* ``"classical"``: :class:`asvdock.control.ClassicalController` (guidance + DP + thrust allocation);
* ``"package.module:callable"``: a user's own function ``obs (N, d) -> action (N, k)`` in [-1, 1]
  (a class found there is instantiated with the :class:`~asvdock.sim.phase.Phase`);
* or, from Python, any such object directly.

Whatever the kind, :func:`resolve_controller` returns a :class:`BatchedController` whose
``act(obs, eta, nu, target)`` gives normalised actions ``(N, k)`` for N vessels.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from asvdock.sim.phase import Phase, observing


class ControllerError(ValueError):
    """A controller string or object that cannot be used; the message says why and what to use instead."""


CONTROLLER_HELP = (
    "CONTROLLER is an agent file, a bundled agent's name (e.g. LP5), 'classical', "
    "or 'package.module:callable' (a function obs (N, d) -> action (N, k) in [-1, 1])"
)


@dataclass
class BatchedController:
    """One interface over agents, state-based controllers and plain callables.

    ``kind`` is ``"agent"``, ``"state"`` (needs the true state: ``act_state(eta, nu, target)``)
    or ``"callable"``. ``phase`` is the phase the controller was made for, if it says.
    """

    name: str
    kind: str
    target: Any
    phase: str | None = None
    observation_names: tuple[str, ...] | None = None
    action_names: tuple[str, ...] | None = None
    """The actuators an agent sets (None: whatever the phase has)."""

    @property
    def needs_state(self) -> bool:
        """True if the controller reads the true pose and velocity instead of the observations."""
        return self.kind == "state"

    def reset(self, num_vessels: int) -> None:
        """Start new episodes for all ``num_vessels`` vessels (controllers with memory forget it)."""
        reset = getattr(self.target, "reset", None)
        if reset is None:
            return
        if self.kind == "state":
            reset(indices=None)
        else:
            reset()

    def act(self, obs: np.ndarray, eta: np.ndarray, nu: np.ndarray, target: np.ndarray, num_actions: int) -> np.ndarray:
        """Normalised actions ``(N, num_actions)`` for observations ``obs (N, d)``.

        ``eta``, ``nu`` (over ground) and ``target`` ``(N, 3)`` are the true state [m, rad, m/s, rad/s],
        read only by state-based controllers.
        """
        if self.kind == "state":
            action = self.target.act_state(eta, nu, target)
        elif self.kind == "agent" or hasattr(self.target, "act"):
            action = self.target.act(obs, deterministic=True)
        else:
            action = self.target(obs)
        return _checked_action(self.name, action, len(obs), num_actions)


def _checked_action(name: str, action: Any, n: int, k: int) -> np.ndarray:
    array = np.asarray(action, dtype=float)
    if array.shape == (k,):
        array = np.tile(array, (n, 1))
    if array.shape != (n, k):
        raise ControllerError(f"controller '{name}' returned actions of shape {array.shape}; expected ({n}, {k})")
    return array


def resolve_controller(controller: Any, phase: Phase | None = None) -> BatchedController:
    """A :class:`BatchedController` for a CONTROLLER string or a controller object.

    ``phase`` is needed for ``classical`` and for classes found at ``module:callable``;
    for agents it is checked against the agent's observations.
    """
    if isinstance(controller, BatchedController):
        return controller
    if not isinstance(controller, str | Path):
        return wrap_controller(controller, name=type(controller).__name__, phase=phase)
    text = str(controller).strip()
    if not text:
        raise ControllerError(f"empty controller; {CONTROLLER_HELP}")
    if text == "classical":
        return _classical(phase)
    if ":" in text and not Path(text).exists():
        return _from_import(text, phase)
    return _agent(text, phase)


def wrap_controller(obj: Any, name: str, phase: Phase | None = None) -> BatchedController:
    """Wrap an agent-like object (``.act``), a state-based controller (``needs_state``) or a callable."""
    if getattr(obj, "needs_state", False):
        if not hasattr(obj, "act_state"):
            raise ControllerError(f"controller '{name}' has needs_state = True but no act_state(eta, nu, target)")
        return BatchedController(name, "state", obj, phase=_phase_name(obj))
    if hasattr(obj, "act"):
        names, actions = getattr(obj, "observation_names", None), getattr(obj, "action_names", None)
        wrapped = BatchedController(
            name,
            "agent",
            obj,
            phase=_phase_name(obj),
            observation_names=tuple(names) if names else None,
            action_names=tuple(actions) if actions else None,
        )
        if phase is not None:
            check_compatible(wrapped, observing(phase, wrapped.observation_names))
        return wrapped
    if callable(obj):
        return BatchedController(name, "callable", obj)
    raise ControllerError(
        f"controller '{name}' ({type(obj).__name__}) is neither callable nor has act() or act_state(); "
        + CONTROLLER_HELP
    )


def _phase_name(obj: Any) -> str | None:
    phase = getattr(obj, "evaluation_phase", None) or getattr(obj, "phase", None)
    if phase is None:
        return None
    return phase if isinstance(phase, str) else getattr(phase, "name", None)


def check_compatible(controller: BatchedController, phase: Phase) -> None:
    """Raise :class:`ControllerError` if an agent sets other actuators or observes other quantities than
    ``phase`` has."""
    actions = controller.action_names
    if actions is not None and tuple(actions) != tuple(phase.actions):
        raise ControllerError(
            f"agent '{controller.name}' (phase {controller.phase}) sets {list(actions)}, but phase {phase.name} "
            f"has the actuators {list(phase.actions)}; evaluate it with --phase {controller.phase}"
        )
    names = controller.observation_names
    if names is not None and tuple(names) != tuple(phase.observation_names):
        raise ControllerError(
            f"agent '{controller.name}' (phase {controller.phase}) observes {list(names)}, but phase "
            f"{phase.name} provides {list(phase.observation_names)}; evaluate it with --phase {controller.phase}"
        )


def _classical(phase: Phase | None) -> BatchedController:
    try:
        control = importlib.import_module("asvdock.control")
    except ModuleNotFoundError as error:
        if error.name != "asvdock.control":
            raise
        raise ControllerError(
            "the classical controller (asvdock.control, issue 7) is not part of this installation yet; "
            "use an agent file or 'package.module:callable'"
        ) from error
    if phase is None:
        raise ControllerError("the classical controller needs a phase: give --phase")
    return wrap_controller(control.ClassicalController(phase), name="classical", phase=phase)


def _from_import(text: str, phase: Phase | None) -> BatchedController:
    module_name, _, attribute = text.partition(":")
    if not module_name or not attribute:
        raise ControllerError(f"'{text}': expected 'package.module:callable'")
    if "" not in sys.path and str(Path.cwd()) not in sys.path:
        sys.path.insert(0, str(Path.cwd()))  # as `python -m` does: the user's own module in the current folder
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise ControllerError(f"'{text}': cannot import module '{module_name}': {error}") from error
    obj: Any = module
    for part in attribute.split("."):
        if not hasattr(obj, part):
            raise ControllerError(f"'{text}': module '{module_name}' has no attribute '{attribute}'")
        obj = getattr(obj, part)
    if isinstance(obj, type):
        obj = obj(phase) if phase is not None else obj()
    return wrap_controller(obj, name=text, phase=phase)


def _agent(text: str, phase: Phase | None) -> BatchedController:
    try:
        agents = importlib.import_module("asvdock.agents.files")
    except ModuleNotFoundError as error:
        if error.name != "asvdock.agents.files":
            raise
        what = "an agent file" if Path(text).exists() else f"'{text}' (not a file: a bundled agent's name?)"
        raise ControllerError(
            f"cannot load {what}: agent files need asvdock.agents.files (issue 3), which is not part of this "
            "installation yet; use 'classical' or 'package.module:callable'"
        ) from error
    try:
        agent = agents.load_agent(text)
    except (FileNotFoundError, KeyError, ValueError) as error:
        raise ControllerError(f"cannot load agent '{text}': {error}; {CONTROLLER_HELP}") from error
    return wrap_controller(agent, name=text, phase=phase)


def constant_controller(action: np.ndarray | list[float]) -> Callable[[np.ndarray], np.ndarray]:
    """A callable that always returns the normalised ``action`` (k,) for every vessel (tests, baselines)."""
    fixed = np.asarray(action, dtype=float)

    def act(obs: np.ndarray) -> np.ndarray:
        return np.tile(fixed, (len(obs), 1))

    return act
