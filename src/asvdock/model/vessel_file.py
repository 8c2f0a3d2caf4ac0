"""The vessel file's schema (docs/model.md section 2): a pydantic model of its keys, each value checked.

Units as the file gives them: tonnes, kN, kNm, metres, seconds, and degrees where the key says so
(``azimuth_angle_deg``). :func:`asvdock.model.vessel.load_vessel` turns a checked file into
:class:`~asvdock.model.vessel.VesselParams`.

The optional ``[uncertainty]`` table (:class:`Uncertainty`, docs/model.md "Model error") gives the
distributions the simulator draws the plant's parameters from at each episode's reset: relative factors
[-] on the mass, the damping and the thrusters' force limits, and the thrusters' first-order response time
[s]. Without it the plant is the nominal model.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, StrictFloat, field_validator, model_validator

from asvdock.model.geometry import halfspaces_from_vertices, is_strictly_convex
from asvdock.util.schema import Range, StrictModel

Row3 = tuple[StrictFloat, StrictFloat, StrictFloat]
Matrix3 = tuple[Row3, Row3, Row3]
Point = tuple[StrictFloat, StrictFloat]

MAX_NORMAL_SIGMA = 1.0 / 3.0
"""Largest ``normal_sigma`` of a :class:`Distribution`: its factor, clipped to 1 +- 3 sigma, stays positive."""


class Distribution(StrictModel):
    """The distribution of one relative factor k [-] (1: the nominal value), drawn once per episode and vessel.

    Give one of ``uniform = [low, high]``: k ~ U[low, high] with 0 < low <= high; or ``normal_sigma = s``:
    k = 1 + s z with z ~ N(0, 1) clipped to [-3, 3], 0 < s <= 1/3 (so that k > 0).
    """

    uniform: Range | None = None
    """[low, high] of a uniform factor [-], 0 < low <= high."""
    normal_sigma: StrictFloat | None = Field(None, gt=0.0, le=MAX_NORMAL_SIGMA)
    """Standard deviation s [-] of a normal factor about 1, clipped to 1 +- 3 s."""

    @field_validator("uniform")
    @classmethod
    def _positive(cls, value: tuple[float, float] | None) -> tuple[float, float] | None:
        if value is not None and value[0] <= 0:
            raise ValueError(f"a factor must be positive, got low {value[0]}")
        return value

    @model_validator(mode="after")
    def _one_kind(self) -> Distribution:
        if (self.uniform is None) == (self.normal_sigma is None):
            raise ValueError("give one of uniform = [low, high] or normal_sigma")
        return self


Factors3 = tuple[Distribution, Distribution, Distribution]


class Uncertainty(StrictModel):
    """The ``[uncertainty]`` table: how far the plant may be from the nominal model, drawn per episode.

    Every key is optional (absent: that part of the plant is nominal). For each part, give either the whole
    (one factor) or its ``_diagonal``/``_each`` form (three factors), not both.
    """

    mass: Distribution | None = None
    """Factor k of the whole mass matrix: M_plant = k M (rigid-body plus added mass)."""
    mass_diagonal: Factors3 | None = None
    """Factors (k_u, k_v, k_r) of surge, sway, yaw: M_plant = S M S, S = diag(sqrt k): M_ii scaled by k_i,
    M_ij by sqrt(k_i k_j) (symmetric positive definite stays so)."""
    damping: Distribution | None = None
    """Factor k of the whole damping matrix: D_plant = k D."""
    damping_diagonal: Factors3 | None = None
    """Factors (k_u, k_v, k_r): D_plant = S D S, S = diag(sqrt k)."""
    force_limits: Distribution | None = None
    """Factor k of all three thrusters' force limits: each delivers its commanded force saturated to
    k [low, high] [kN] (the commands themselves stay within the nominal limits, so k > 1 changes nothing)."""
    force_limits_each: Factors3 | None = None
    """Factors (k_1, k_2, k_3) of azimuth 1, azimuth 2 and the tunnel thruster, drawn independently."""
    thrust_time_constant: Range | None = None
    """[low, high] [s], 0 <= low: the thrusters' first-order time constant T, drawn uniformly; the
    delivered force f follows the command f_c as f' = (f_c - f) / T (nominal: T = 0, instantaneous)."""

    @field_validator("thrust_time_constant")
    @classmethod
    def _not_negative(cls, value: tuple[float, float] | None) -> tuple[float, float] | None:
        if value is not None and value[0] < 0:
            raise ValueError(f"a time constant is at least 0 s, got low {value[0]}")
        return value

    @model_validator(mode="after")
    def _whole_or_parts(self) -> Uncertainty:
        for whole, parts in WHOLE_OR_PARTS:
            if getattr(self, whole) is not None and getattr(self, parts) is not None:
                raise ValueError(f"give {whole} or {parts}, not both")
        return self


WHOLE_OR_PARTS = (("mass", "mass_diagonal"), ("damping", "damping_diagonal"), ("force_limits", "force_limits_each"))
"""The parts of :class:`Uncertainty` given as one factor or as three."""


class VesselFile(StrictModel):
    """A vessel with two azimuth thrusters and one tunnel thruster (the thesis's, ``data/vessel.toml``)."""

    name: str | None = None
    mass: Matrix3
    """M: rigid-body plus added mass [t, t m, t m^2], symmetric positive definite."""
    damping: Matrix3
    """D: linear damping [kN s/m, kN s, kNm s], its symmetric part positive definite."""
    azimuth_positions: tuple[Point, Point]
    """Body-frame (x_b, y_b) of the two azimuths [m]."""
    azimuth_force_kn: Range
    """[low, high] azimuth force [kN]."""
    azimuth_angle_deg: Range
    """[low, high] azimuth angle [deg]."""
    tunnel_position: Point
    """Body-frame (x_b, y_b) of the tunnel thruster [m]."""
    tunnel_force_kn: Range
    """[low, high] tunnel force [kN]."""
    hull: list[Point]
    """Hull polygon in the body frame [m]: convex, at least 3 vertices, the origin inside."""
    safety_factor: StrictFloat = Field(1.1, ge=1.0, le=10.0)
    """Scale of the safety hull S_b about the origin."""
    time_step: StrictFloat = Field(1.0, ge=1e-3, le=10.0)
    """Euler step h [s]."""
    uncertainty: Uncertainty | None = None
    """The plant's per-episode model error (:class:`Uncertainty`); None: the plant is this nominal model."""

    @field_validator("mass")
    @classmethod
    def _positive_definite(cls, value: Matrix3) -> Matrix3:
        mass = np.array(value)
        if not np.allclose(mass, mass.T) or np.any(np.linalg.eigvalsh(mass) <= 0):
            raise ValueError("must be symmetric positive definite")
        return value

    @field_validator("damping")
    @classmethod
    def _dissipative(cls, value: Matrix3) -> Matrix3:
        damping = np.array(value)
        if np.any(np.linalg.eigvalsh(damping + damping.T) <= 0):
            raise ValueError("its symmetric part must be positive definite")
        return value

    @field_validator("hull")
    @classmethod
    def _convex(cls, value: list[Point]) -> list[Point]:
        if not is_strictly_convex(np.array(value, dtype=float).reshape(-1, 2)):
            raise ValueError("the polygon must be convex with at least 3 vertices")
        return value

    @model_validator(mode="after")
    def _origin_inside(self) -> VesselFile:
        _, b = halfspaces_from_vertices(np.array(self.hull))
        if np.any(b <= 0):  # b_i: the origin's distance inside edge i
            raise ValueError("hull: the body origin must lie inside the hull")
        return self
