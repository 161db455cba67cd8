"""Pointing map: a target direction in the site's horizon frame ↔ the platform orientation.

Frames
------
* **Site horizon frame** ``ENU``: ``e`` east, ``n`` north, ``u`` up. A target of azimuth
  ``A`` (from north, positive towards east, [rad]) and elevation ``h`` (above the horizon,
  [rad]) has the unit direction ``d = (cos h sin A, cos h cos A, sin h)``.
* **Base frame** ``OXYZ`` of the mechanism (SPEC §1): its axes expressed in ``ENU`` are the
  columns of the mounting rotation ``M`` (:attr:`Mount.rotation`), so ``d_ENU = M d_base``.
* **Platform normal**: ``n = [R] e_z`` with ``[R] = Rx(α) Ry(β) Rz(γ)`` (SPEC §3).

The mount is given like a PV surface: ``surface_azimuth`` (where the base normal ``Z``
points, from north, positive towards east), ``surface_tilt`` (angle of the base plane from
the horizontal: 0 = base flat with ``Z`` up, π/2 = a vertical wall) and ``roll`` (rotation
of ``X`` about ``Z`` away from the "uphill" direction of the base plane). The paper's wall
mount (SPEC §6: ``X`` up, ``Z`` south) is ``(π, π/2, 0)``, :data:`WALL`, whose axes are
``X`` = up, ``Y`` = west, ``Z`` = south. The roof mount :data:`ROOF` is ``(π, 0, 0)``:
``X`` = north, ``Y`` = west, ``Z`` = up (the wall mount tilted back about its ``Y`` axis).

Closed-form orientation (derivation)
------------------------------------
``Rz(γ)`` leaves ``e_z`` unchanged, so the normal does not depend on γ::

    n = Rx(α) Ry(β) e_z = Rx(α) (sin β, 0, cos β) = (sin β, −sin α cos β, cos α cos β).

Given the target in base axes ``n = Mᵀ d``, the first component gives ``β = asin(n_x)``
and the last two ``tan α = −n_y / n_z`` with ``cos β ≥ 0``, i.e.
``α = atan2(−n_y, n_z)``. Restricting β to ``[−π/2, π/2]`` makes the solution unique
(the other root ``(α + π, π − β)`` is excluded) except at ``n_x = ±1``, where α is
arbitrary and 0 is returned. γ then follows from the secondary coordinates
(:func:`rrs_pin.mechanisms.rrs.geometry.secondary_coordinates`); it turns the dish about its own
axis only.

For the wall mount ``n_base = (sin h, −cos h sin A, −cos h cos A)``, hence
``β = θ = h`` (the elevation, as the paper says) and ``α = φ = π − A`` wrapped to
``(−π, π]``: φ is the azimuth counted from south, positive towards east. Cardinal
directions on the horizon: south → ``(0, 0)``, east → ``(π/2, 0)``, west → ``(−π/2, 0)``,
north → ``(π, 0)`` (behind the wall); the zenith → ``(0, π/2)``.

For the roof mount ``n_base = (cos h cos A, −cos h sin A, sin h)``: the zenith → ``(0, 0)``,
a target due north at elevation h → ``(0, π/2 − h)``, due south → ``(0, −(π/2 − h))``,
due east → ``(π/2 − h, 0)``, due west → ``(−(π/2 − h), 0)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rrs_pin.core.exceptions import RrsPinError
from rrs_pin.mechanisms.registry import MechanismLike, as_mechanism

if TYPE_CHECKING:
    from rrs_pin.mechanisms.interface import Mechanism

__all__ = [
    "ROOF",
    "WALL",
    "Mount",
    "PointingSolution",
    "angle_between",
    "az_el_from_direction",
    "base_gravity",
    "direction_from_az_el",
    "normal_from_orientation",
    "orientation_from_normal",
    "orientation_from_target",
    "pointing_error",
    "pointing_mechanism",
    "pointing_poses",
    "spin_angle",
    "target_from_orientation",
]

FloatArray = NDArray[np.float64]
STANDARD_GRAVITY = 9.80665


def wrap_angle(x: ArrayLike) -> FloatArray:
    """Wrap angles to ``(−π, π]`` [rad]."""
    x = np.asarray(x, dtype=float)
    return np.pi - np.mod(np.pi - x, 2.0 * np.pi)


def _finite_angle(name: str, value: float) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"mount {name} must be a real number [rad], got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"mount {name} must be finite [rad], got {value!r}")
    return x


@dataclass(frozen=True)
class Mount:
    """Orientation of the mechanism's base in the site's horizon frame.

    Attributes:
        surface_azimuth: azimuth of the base normal ``Z`` from north, positive towards east
            [rad] (π: the base faces south).
        surface_tilt: angle of the base plane from the horizontal [rad] (0: ``Z`` up,
            π/2: vertical wall).
        roll: rotation of ``X`` about ``Z`` from the uphill direction of the base plane
            [rad] (at zero tilt the uphill direction is the limit one, opposite to the
            surface azimuth).
    """

    surface_azimuth: float = math.pi
    surface_tilt: float = math.pi / 2.0
    roll: float = 0.0

    def __post_init__(self) -> None:
        for f in ("surface_azimuth", "surface_tilt", "roll"):
            object.__setattr__(self, f, _finite_angle(f, getattr(self, f)))

    @property
    def rotation(self) -> FloatArray:
        """``M``: columns are the base axes ``X, Y, Z`` in ENU (``d_ENU = M d_base``)."""
        a, t, p = self.surface_azimuth, self.surface_tilt, self.roll
        n = np.array([math.sin(t) * math.sin(a), math.sin(t) * math.cos(a), math.cos(t)])
        up = np.array([-math.cos(t) * math.sin(a), -math.cos(t) * math.cos(a), math.sin(t)])
        w = np.cross(n, up)
        x = math.cos(p) * up + math.sin(p) * w
        y = np.cross(n, x)
        return np.stack([x, y, n], axis=-1)

    @classmethod
    def from_matrix(cls, rotation: ArrayLike, tol: float = 1e-6) -> Mount:
        """The mount whose :attr:`rotation` is ``rotation`` (a proper rotation matrix).

        Raises:
            ValueError: when ``rotation`` is not 3x3, orthonormal to ``tol`` and of det +1.
        """
        m = np.array(rotation, dtype=float)
        if m.shape != (3, 3) or not np.all(np.isfinite(m)):
            raise ValueError(f"a mount rotation must be a finite 3x3 matrix, got shape {m.shape}")
        if np.max(np.abs(m.T @ m - np.eye(3))) > tol or np.linalg.det(m) < 0.0:
            raise ValueError("a mount rotation must be orthonormal with determinant +1")
        n, x = m[:, 2], m[:, 0]
        tilt = math.acos(max(-1.0, min(1.0, float(n[2]))))
        azimuth = math.atan2(n[0], n[1]) % (2 * math.pi) if math.sin(tilt) > 1e-12 else math.pi
        base = cls(azimuth, tilt, 0.0).rotation
        roll = math.atan2(float(x @ base[:, 1]), float(x @ base[:, 0]))
        return cls(azimuth, tilt, roll)

    @classmethod
    def from_spec(cls, text: str) -> Mount:
        """Parse a mount: ``wall``, ``roof``, ``AZ,TILT[,ROLL]`` in degrees (surface azimuth
        from north, tilt from horizontal, roll), or nine numbers ``m11,m12,...,m33`` (the
        row-major rotation whose columns are the base axes in ENU).

        Raises:
            ValueError: with a one-line message when the text does not parse.
        """
        t = str(text).strip().lower()
        if t == "wall":
            return cls.wall()
        if t == "roof":
            return cls.roof()
        parts = [p for p in t.replace(";", ",").replace(" ", ",").split(",") if p]
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            vals = []
        if not vals or not all(math.isfinite(v) for v in vals):
            raise ValueError(
                f"bad mount {text!r}: use wall, roof, AZ,TILT[,ROLL] in degrees "
                "or 9 numbers of a rotation matrix"
            )
        if len(vals) in (2, 3):
            roll = vals[2] if len(vals) == 3 else 0.0
            return cls(math.radians(vals[0]), math.radians(vals[1]), math.radians(roll))
        if len(vals) == 9:
            return cls.from_matrix(np.array(vals).reshape(3, 3))
        raise ValueError(f"bad mount {text!r}: expected 2, 3 or 9 numbers, got {len(vals)}")

    @classmethod
    def wall(cls) -> Mount:
        """The paper's mount (SPEC §6): vertical south-facing wall, ``X`` up, ``Z`` south."""
        return cls(math.pi, math.pi / 2.0, 0.0)

    @classmethod
    def roof(cls) -> Mount:
        """Flat roof: ``Z`` up, ``X`` north, ``Y`` west (the wall mount tilted back)."""
        return cls(math.pi, 0.0, 0.0)


WALL = Mount.wall()
ROOF = Mount.roof()


def base_gravity(mount: Mount, g: float = 9.81) -> tuple[float, float, float]:
    """Gravity in base axes for this mount [m/s²] (``Mᵀ (0, 0, −g)``); WALL gives (−g, 0, 0).

    The default ``g`` is the SPEC's 9.81 m/s², so ``Design.replace(gravity=...)`` of the wall
    mount reproduces the paper's design exactly.
    """
    v = mount.rotation.T @ np.array([0.0, 0.0, -g])
    v[np.abs(v) < 1e-15] = 0.0
    return (float(v[0]), float(v[1]), float(v[2]))


# ----------------------------------------------------------------------------- directions
def direction_from_az_el(azimuth: ArrayLike, elevation: ArrayLike) -> FloatArray:
    """Unit vectors in ENU of targets (azimuth from north towards east, elevation) [rad].

    Returns:
        Array of shape S + (3,).
    """
    a, h = np.broadcast_arrays(np.asarray(azimuth, dtype=float), np.asarray(elevation, dtype=float))
    ch = np.cos(h)
    return np.stack([ch * np.sin(a), ch * np.cos(a), np.sin(h)], axis=-1)


def az_el_from_direction(d: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Azimuth in ``[0, 2π)`` and elevation in ``[−π/2, π/2]`` of ENU vectors ``d`` [rad]."""
    v = np.asarray(d, dtype=float)
    norm = np.linalg.norm(v, axis=-1)
    az = np.mod(np.arctan2(v[..., 0], v[..., 1]), 2.0 * np.pi)
    el = np.arcsin(np.clip(v[..., 2] / norm, -1.0, 1.0))
    return az, el


def angle_between(u: ArrayLike, v: ArrayLike) -> FloatArray:
    """Angle between vectors (last axis) [rad], accurate at small angles (atan2 form)."""
    a, b = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


# ----------------------------------------------------------------------------- orientation
def normal_from_orientation(alpha: ArrayLike, beta: ArrayLike) -> FloatArray:
    """Platform normal ``[R] e_z = (sin β, −sin α cos β, cos α cos β)`` in base axes."""
    a, b = np.broadcast_arrays(np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float))
    cb = np.cos(b)
    return np.stack([np.sin(b), -np.sin(a) * cb, np.cos(a) * cb], axis=-1)


def orientation_from_normal(n: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``(α, β)`` with ``Rx(α) Ry(β) e_z = n/|n|``: ``β = asin n_x``, ``α = atan2(−n_y, n_z)``.

    Returns:
        α in ``(−π, π]`` and β in ``[−π/2, π/2]`` [rad]; α = 0 where ``n = ±e_x``.
    """
    v = np.asarray(n, dtype=float)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    beta = np.arcsin(np.clip(v[..., 0], -1.0, 1.0))
    pole = np.hypot(v[..., 1], v[..., 2]) < 1e-12
    alpha = np.where(pole, 0.0, np.arctan2(-v[..., 1], v[..., 2]))
    return wrap_angle(alpha), beta


class PointingSolution(NamedTuple):
    """Orientation that points the platform normal at a target (arrays of shape S).

    Attributes:
        alpha: α = φ [rad] in (−π, π].
        beta: β = θ [rad] in [−π/2, π/2].
        gamma: γ from the secondary coordinates [rad] (``None`` when no mechanism was
            given).
        normal: the target direction in base axes, S + (3,).
    """

    alpha: FloatArray
    beta: FloatArray
    gamma: FloatArray | None
    normal: FloatArray


def orientation_from_target(
    azimuth: ArrayLike,
    elevation: ArrayLike,
    mount: Mount = WALL,
    design: MechanismLike | None = None,
) -> PointingSolution:
    """Platform orientation ``(α, β)`` whose normal points at a target (closed form).

    Args:
        azimuth: target azimuth from north, positive towards east [rad].
        elevation: target elevation above the horizon [rad].
        mount: base mounting rotation (default: the paper's wall mount).
        design: a mechanism (or a family design): when given, γ is its task frame's spin
            at the orientation (its working height; a secondary coordinate).

    Returns:
        A :class:`PointingSolution`; see the module docstring for the derivation.
    """
    d = direction_from_az_el(azimuth, elevation)
    n = d @ mount.rotation  # Mᵀ d, row-vector form
    alpha, beta = orientation_from_normal(n)
    gamma = None
    if design is not None:
        gamma = spin_angle(pointing_mechanism(design), alpha, beta)
    return PointingSolution(alpha, beta, gamma, n)


def target_from_orientation(
    alpha: ArrayLike, beta: ArrayLike, mount: Mount = WALL
) -> tuple[FloatArray, FloatArray]:
    """Azimuth (from north, ``[0, 2π)``) and elevation [rad] the platform normal points at."""
    n = normal_from_orientation(alpha, beta)
    return az_el_from_direction(n @ mount.rotation.T)


def pointing_error(
    alpha: ArrayLike,
    beta: ArrayLike,
    azimuth: ArrayLike,
    elevation: ArrayLike,
    mount: Mount = WALL,
) -> FloatArray:
    """Angle between the platform normal at ``(α, β)`` and the target direction [rad]."""
    n = normal_from_orientation(alpha, beta)
    d = direction_from_az_el(azimuth, elevation) @ mount.rotation
    return angle_between(n, d)


# ----------------------------------------------------------------------------- mechanisms
def pointing_mechanism(mech: MechanismLike) -> Mechanism:
    """The mechanism of ``mech`` (a mechanism or a family design), checked to be able to point.

    Raises:
        RrsPinError: its main coordinates do not include ``alpha`` and ``beta``.
    """
    m = as_mechanism(mech)
    if not m.can_point:
        raise RrsPinError(
            f"{m.name} cannot point a boresight: its main coordinates {list(m.coordinates)} "
            "do not include alpha and beta (the task frame's z axis is R[:, 2] with "
            "R = Rx(alpha) Ry(beta) Rz(gamma))"
        )
    return m


def pointing_poses(mech: Mechanism, alpha: Any, beta: Any, z: Any = None) -> FloatArray:
    """Main coordinates (S, m) of the orientations ``(α, β)`` (shape S) at height ``z``.

    ``Z`` is set when the mechanism has that coordinate (and ``z`` is given); every other
    coordinate keeps its :meth:`~rrs_pin.mechanisms.interface.Mechanism.working_pose` value.
    """
    a = np.asarray(alpha, dtype=float)
    b = np.asarray(beta, dtype=float)
    zz = np.asarray(np.nan if z is None else z, dtype=float)
    shape = (
        a.shape
        if a.shape == b.shape and zz.ndim == 0
        else np.broadcast_shapes(a.shape, b.shape, zz.shape)
    )  # the assignments below broadcast
    names = mech.coordinates
    x = np.empty((*shape, len(names)))
    x[...] = mech.working_pose()
    x[..., names.index("alpha")] = a
    x[..., names.index("beta")] = b
    if z is not None and "Z" in names:
        x[..., names.index("Z")] = zz
    return x


def spin_angle(mech: Mechanism, alpha: Any, beta: Any, z: Any = None) -> FloatArray:
    """γ of the task frame (``R = Rx(α) Ry(β) Rz(γ)``) at the orientations ``(α, β)`` [rad]:
    the turn of the dish about its own axis, a secondary coordinate (NaN where open)."""
    _, rot = mech.task_pose(pointing_poses(mech, alpha, beta, z))
    return np.asarray(np.arctan2(-rot[..., 0, 1], rot[..., 0, 0]), dtype=float)
