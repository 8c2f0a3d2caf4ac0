"""``SB3VecEnv``: the batched environment as a Stable-Baselines3 ``VecEnv``.

Stable-Baselines3 expects a list of per-env info dicts, ``terminal_observation``
for an episode that ended in this step (the env has already reset it) and
``TimeLimit.truncated`` when the time limit rather than a contact ended it.
Only ended episodes get entries, so the per-step cost stays small.

:meth:`SB3VecEnv.get_state` and :meth:`SB3VecEnv.set_state` capture and restore everything that
changes as the batch is stepped (vessel states, targets, currents, step counters, last actions, the
measurements, the reset generators, a contact shield's state and generator, the disturbance
processes, and the sensors, the observer and the estimate's rates where the simulator has them (their
measurements are recomputed from the restored estimate), each vessel's drawn plant and delivered thrust
(docs/model.md "Model error"), as arrays and JSON, so that a restored env steps exactly as
the one it was captured from.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from asvdock.envs.vector import DockingVectorEnv


class SB3VecEnv(VecEnv):
    """Adapter from :class:`DockingVectorEnv` to SB3's ``VecEnv`` API."""

    def __init__(self, env: DockingVectorEnv) -> None:
        self.env = env
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
        self._actions: np.ndarray | None = None

    def reset(self):
        seed = self._seeds[0]
        obs, _ = self.env.reset(seed=seed)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self):
        obs, reward, terminated, truncated, info = self.env.step(self._actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for index in np.flatnonzero(dones):
            infos[index] = {
                "terminal_observation": info["final_obs"][index],
                "TimeLimit.truncated": bool(truncated[index]),
            }
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        self.env.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.env, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.env, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        result = getattr(self.env, method_name)(*method_args, **method_kwargs)
        return [result] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        return [indices] if isinstance(indices, int) else list(indices)

    # ------------------------------------------------------------------- exact state
    def _state_parts(self) -> dict[str, Any]:
        """The objects whose attributes hold the env's changing state (None where absent)."""
        simulator = self.env.simulator
        return {
            "vector": self.env,
            "simulator": simulator,
            "measurements": simulator.measurements,
            "shield": getattr(simulator, "_shield", None),
            "navigation": simulator.navigation,
            "estimate": simulator.estimate,
        }

    def get_state(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """The env's full changing state: ``(arrays, meta)``, arrays by name (no object arrays) and
        JSON-ready metadata (scalars, generator states, pending seeds). Read from the vector env, the
        simulator, its measurements and its shield: every array, numpy generator, tuple of arrays,
        number and None attribute of each (so state the simulator gains later is captured too)."""
        arrays: dict[str, np.ndarray] = {}
        parts: dict[str, Any] = {}
        for name, part in self._state_parts().items():
            parts[name] = None if part is None else _part_state(part, name, arrays)
        seeds = [None if seed is None else int(seed) for seed in self._seeds]
        return arrays, {"format": 1, "num_envs": self.num_envs, "parts": parts, "seeds": seeds}

    def set_state(self, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> None:
        """Restore a state from :meth:`get_state` of an env built the same way (same phase, batch size
        and options); ``ValueError`` if it does not fit."""
        if meta.get("format") != 1 or meta.get("num_envs") != self.num_envs:
            raise ValueError(
                f"env state: format {meta.get('format')} of {meta.get('num_envs')} envs does not fit "
                f"this env of {self.num_envs}"
            )
        simulator = self.env.simulator
        parts = meta["parts"]
        if parts.get("measurements") is None:
            simulator.measurements = None
        else:
            from asvdock.model.scene import Measurements

            kind = type(simulator.measurements) if simulator.measurements is not None else Measurements
            fields = [field.name for field in dataclasses.fields(kind)]
            values = _restored_values(parts["measurements"], "measurements", arrays, fields)
            simulator.measurements = kind(**{name: values.get(name) for name in fields})
        for name, part in self._state_parts().items():
            if name == "measurements" or part is None or parts.get(name) is None:
                if name in ("shield", "navigation") and (part is None) != (parts.get(name) is None):
                    raise ValueError(f"env state: a {name}'s state for an env without one, or none for one with")
                continue
            for attribute, value in _restored_values(parts[name], name, arrays, None, part).items():
                setattr(part, attribute, value)
        if simulator.estimate is not None:
            simulator.estimate.remeasure()
        self._seeds = list(meta["seeds"])


def _part_state(part: object, prefix: str, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The changing attributes of one object: arrays into ``arrays`` (``prefix.name``, a tuple's
    items ``prefix.name.K``), the rest as JSON entries ``name: [kind, value]``. Views of another
    array attribute of the object (the measurements' rows of their table) are recorded as such."""
    if dataclasses.is_dataclass(part):
        items = [(field.name, getattr(part, field.name)) for field in dataclasses.fields(part)]
    else:
        items = sorted(vars(part).items())
    owners = {name: value for name, value in items if isinstance(value, np.ndarray) and value.base is None}
    entries: dict[str, Any] = {}
    for name, value in items:
        if isinstance(value, np.ndarray):
            row = _row_of(value, owners, name)
            if row is not None:
                entries[name] = ["row", row]
                continue
            _check_plain(value, f"{prefix}.{name}")
            arrays[f"{prefix}.{name}"] = value
            entries[name] = ["array", None]
        elif isinstance(value, np.random.Generator):
            entries[name] = ["generator", value.bit_generator.state]
        elif isinstance(value, tuple) and value and all(isinstance(item, np.ndarray) for item in value):
            for index, item in enumerate(value):
                _check_plain(item, f"{prefix}.{name}.{index}")
                arrays[f"{prefix}.{name}.{index}"] = item
            entries[name] = ["arrays", len(value)]
        elif isinstance(value, bool | np.bool_):
            entries[name] = ["bool", bool(value)]
        elif isinstance(value, int | np.integer):
            entries[name] = ["int", int(value)]
        elif isinstance(value, float | np.floating):
            entries[name] = ["float", float(value)]
        elif value is None:
            entries[name] = ["none", None]
    return entries


def _row_of(value: np.ndarray, owners: dict[str, np.ndarray], name: str) -> list[Any] | None:
    """``[owner, K]`` where ``value`` is row K of another array attribute ``owner`` of the same object."""
    for owner, array in owners.items():
        if owner == name or value.base is not array or array.ndim != value.ndim + 1 or not len(array):
            continue
        offset = value.__array_interface__["data"][0] - array.__array_interface__["data"][0]
        if offset % array.strides[0] == 0 and 0 <= offset // array.strides[0] < len(array):
            row = offset // array.strides[0]
            if np.shares_memory(value, array[row]) and value.shape == array[row].shape:
                return [owner, int(row)]
    return None


def _check_plain(value: np.ndarray, name: str) -> None:
    if value.dtype.hasobject:
        raise TypeError(f"env state: {name} is an object array, which cannot be saved without pickle")


def _restored_values(
    entries: dict[str, Any],
    prefix: str,
    arrays: dict[str, np.ndarray],
    names: list[str] | None,
    part: object | None = None,
) -> dict[str, Any]:
    """The attribute values :func:`_part_state` recorded, as fresh objects (arrays copied, generators
    rebuilt); an array whose shape differs from the one ``part`` has is refused."""
    values: dict[str, Any] = {}
    rows: dict[str, list[Any]] = {}
    for name, (kind, value) in entries.items():
        if names is not None and name not in names:
            raise ValueError(f"env state: {prefix} has no field {name}")
        if kind == "array":
            restored = np.array(arrays[f"{prefix}.{name}"], copy=True, order="K")
            current = getattr(part, name, None) if part is not None else None
            if isinstance(current, np.ndarray) and current.shape != restored.shape:
                raise ValueError(f"env state: {prefix}.{name} has shape {restored.shape}, this env's {current.shape}")
            values[name] = restored
        elif kind == "row":
            rows[name] = value
        elif kind == "arrays":
            items = tuple(np.array(arrays[f"{prefix}.{name}.{index}"], copy=True) for index in range(value))
            current = getattr(part, name, None) if part is not None else None
            values[name] = type(current)(*items) if hasattr(current, "_fields") else items  # a NamedTuple's kind
        elif kind == "generator":
            generator = np.random.Generator(getattr(np.random, value["bit_generator"])())
            generator.bit_generator.state = value
            values[name] = generator
        elif kind == "bool":
            values[name] = bool(value)
        elif kind == "int":
            values[name] = int(value)
        elif kind == "float":
            values[name] = float(value)
        elif kind == "none":
            if part is not None and not _holds_state(getattr(part, name, None)):
                continue  # an object the env builds itself (a renderer): left as it is
            values[name] = None
        else:
            raise ValueError(f"env state: {prefix}.{name} is of unknown kind {kind!r}")
    for name, (owner, row) in rows.items():
        values[name] = values[owner][row]
    return values


def _holds_state(value: object) -> bool:
    """Whether an attribute's value is of a kind :func:`_part_state` records (or None)."""
    if isinstance(value, tuple):
        return bool(value) and all(isinstance(item, np.ndarray) for item in value)
    return value is None or isinstance(value, np.ndarray | np.random.Generator | bool | int | float | np.generic)
