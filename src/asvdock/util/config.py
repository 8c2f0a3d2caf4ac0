"""Reading typed configuration from TOML files, with errors that name the field.

Every data file of asvdock (vessel, harbour, phase, training config) is read
through these helpers, so a bad file fails once, at the edge, with a message
such as ``harbour.toml: docking_area.b: expected 5 finite numbers, got NaN``.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable, Mapping
from difflib import get_close_matches
from pathlib import Path
from typing import Any

import numpy as np


class ConfigError(ValueError):
    """A configuration file or value is invalid; the message names the field."""


def data_path(*parts: str) -> Path:
    """Path of a file bundled in ``asvdock/data``."""
    return Path(__file__).parents[1].joinpath("data", *parts)


def read_toml(path: str | Path) -> dict[str, Any]:
    """Parse a TOML file, turning I/O and syntax errors into :class:`ConfigError`."""
    path = Path(path)
    try:
        with path.open("rb") as stream:
            return tomllib.load(stream)
    except FileNotFoundError as error:
        raise ConfigError(f"{path}: no such file") from error
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{path}: not valid TOML: {error}") from error
    except UnicodeDecodeError as error:
        raise ConfigError(f"{path}: not a text file (TOML is UTF-8): {error.reason} at byte {error.start}") from error
    except IsADirectoryError as error:
        raise ConfigError(f"{path}: a folder, not a TOML file") from error


def beside(path_text: str, folder: Path) -> str:
    """A relative path a file names, found beside that file (in ``folder``) where it is there, else as given
    (from the working directory: a run directory that a later ``--out`` makes, a bundled name)."""
    candidate = folder / path_text
    return str(candidate) if candidate.exists() else path_text


def require(table: Mapping[str, Any], key: str, where: str) -> Any:
    """``table[key]``, or a :class:`ConfigError` naming ``where.key``."""
    if key not in table:
        raise ConfigError(f"{where}: missing field '{key}'")
    return table[key]


def as_array(value: Any, field: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """Convert ``value`` to a finite float array of the given shape (None = any length)."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ConfigError(f"{field}: expected numbers, got {value!r}") from error
    wanted = "x".join("n" if n is None else str(n) for n in shape)
    if array.ndim != len(shape) or any(n is not None and n != m for n, m in zip(shape, array.shape, strict=True)):
        raise ConfigError(f"{field}: expected an array of shape {wanted}, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ConfigError(f"{field}: contains NaN or infinity")
    return array


def as_float(value: Any, field: str, low: float = -np.inf, high: float = np.inf) -> float:
    """Convert ``value`` to a finite float in ``[low, high]``."""
    number = float(as_array(value, field, ()))
    if not low <= number <= high:
        raise ConfigError(f"{field}: {number} is outside [{low}, {high}]")
    return number


def closest_name(name: str, names: Iterable[str], cutoff: float = 0.6) -> str | None:
    """The valid name closest to a misspelt one (difflib ratio at least ``cutoff``), or None."""
    close = get_close_matches(name, list(names), n=1, cutoff=cutoff)
    return close[0] if close else None


def refuse_unknown_keys(table: Mapping[str, Any], known: Iterable[str], where: str) -> None:
    """A :class:`ConfigError` for the first key of ``table`` not in ``known``, with the closest known name."""
    known = sorted(known)
    for key in table:
        if key not in known:
            close = closest_name(str(key), known)
            hint = f"; did you mean '{close}'?" if close else f"; known: {', '.join(known)}"
            raise ConfigError(f"{where}: unknown key '{key}'{hint}")


def as_int(value: Any, field: str, low: int | None = None) -> int:
    """``value`` if it is a whole number (``1.9`` and ``true`` are errors, not 1), at least ``low``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{field}: must be a whole number, got {value!r}")
    if low is not None and value < low:
        raise ConfigError(f"{field}: must be at least {low}, got {value}")
    return value


def as_bool(value: Any, field: str) -> bool:
    """``value`` if it is ``true`` or ``false`` (TOML booleans only: ``"false"`` is an error, not true)."""
    if not isinstance(value, bool):
        raise ConfigError(f"{field}: must be true or false, got {value!r}")
    return value


def as_range(value: Any, field: str) -> tuple[float, float]:
    """A ``[low, high]`` pair with ``low <= high``."""
    low, high = as_array(value, field, (2,))
    if low > high:
        raise ConfigError(f"{field}: lower bound {low} exceeds upper bound {high}")
    return float(low), float(high)


def deep_merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """Recursively merge ``override`` into a copy of ``base`` (tables merge, values replace)."""
    merged = dict(base)
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = deep_merge(merged[key], value)
        else:
            merged[key] = value
    return merged
