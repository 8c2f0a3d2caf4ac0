"""The vessel file's schema (docs/model.md section 2): a pydantic model of its keys, each value checked.

Units as the file gives them: tonnes, kN, kNm, metres, seconds, and degrees where the key says so
(``azimuth_angle_deg``). :func:`asvdock.model.vessel.load_vessel` turns a checked file into
:class:`~asvdock.model.vessel.VesselParams`.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field, StrictFloat, field_validator, model_validator

from asvdock.model.geometry import halfspaces_from_vertices, is_strictly_convex
from asvdock.util.schema import Range, StrictModel

Row3 = tuple[StrictFloat, StrictFloat, StrictFloat]
Matrix3 = tuple[Row3, Row3, Row3]
Point = tuple[StrictFloat, StrictFloat]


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
