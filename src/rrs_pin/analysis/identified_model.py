"""An identified dynamic model: its parameters, JSON form, and inverse dynamics with it.

The model is what :func:`rrs_pin.analysis.identification.identify` returns and
``rrs-pin identify`` writes: base parameters with their meaning, friction coefficients,
covariances, fit statistics, and the standard parameters consistent with the base ones that
give the reactions (and so the friction loads). ``rrs-pin --identified FILE dynamics`` predicts
with it through :func:`identified_dynamics`.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from rrs_pin.analysis.dynamics import DynamicsResult, _check_inputs
from rrs_pin.analysis.ident_checks import friction_issues, standard_issues
from rrs_pin.analysis.ident_data import IdentificationDataError
from rrs_pin.analysis.ident_regressor import (
    FrictionCoefficients,
    base_parameters,
    chain_regressor,
    coefficients_from_vector,
    coefficients_to_vector,
    friction_names,
    friction_regressor,
    friction_torques,
    joint_loads,
    reactions,
    set_standard_parameters,
    standard_names,
    standard_parameters,
)
from rrs_pin.analysis.projected_dynamics import pinocchio_state
from rrs_pin.analysis.trajectory import Trajectory, check_reachable, sample
from rrs_pin.atomic import write_text_atomic
from rrs_pin.core.exceptions import RrsPinError
from rrs_pin.core.inputs import read_input_text
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.friction import FrictionResult
from rrs_pin.mechanisms.rrs.kinematics import joint_motion
from rrs_pin.mechanisms.rrs.model import RrsChainModel
from rrs_pin.mechanisms.rrs.urdf import Variant

__all__ = [
    "FORMAT",
    "IdentifiedModel",
    "check_identified_model",
    "identified_dynamics",
    "identified_trajectory_dynamics",
    "physical_issues",
    "prediction_std",
]

FloatArray = NDArray[np.float64]
FORMAT = "rrs-pin identified model 1"


@dataclass(frozen=True, eq=False)
class IdentifiedModel:
    """An identified dynamic model: base parameters, friction, covariance, fit statistics.

    Attributes:
        design: geometry (and nominal values) the model was identified on.
        base_names, base_meanings: each base parameter and its standard-parameter combination.
        base_values, base_std: estimates and standard deviations (SI units).
        friction_names, friction_values, friction_std: friction coefficients (``c`` in
            N·m·s/rad, ``mu`` the equivalent Coulomb coefficient, SPEC §6).
        per_joint: friction coefficients per joint (else per class R, r, s).
        covariance: of ``(base, friction)`` in that order.
        standard: standard parameters consistent with the base ones (closest to nominal).
        fixed: names of the parameters the data did not excite (kept at nominal).
        fit: fit statistics (RMS residuals per motor [N·m], condition numbers, samples...).
    """

    design: Design
    base_names: list[str]
    base_meanings: list[str]
    base_values: FloatArray
    base_std: FloatArray
    friction_names: list[str]
    friction_values: FloatArray
    friction_std: FloatArray
    per_joint: bool
    covariance: FloatArray
    standard: FloatArray
    fixed: list[str] = field(default_factory=list)
    fit: dict[str, Any] = field(default_factory=dict)

    def friction_coefficients(self) -> FrictionCoefficients:
        """Per-joint coefficient arrays of the identified friction."""
        return coefficients_from_vector(self.friction_values, self.per_joint)

    def chain(self) -> RrsChainModel:
        """A closed-chain model (``full`` structure) carrying the identified inertias.

        Each body's inertia is ``pin.Inertia.FromDynamicParameters`` of its 10 standard
        parameters (:attr:`standard`); the forward dynamics runs on this model.
        """
        cc = RrsChainModel(self.design, "full")
        set_standard_parameters(cc.model, self.standard)
        return cc

    def crank_masses(self) -> FloatArray:
        """Crank masses of the standard parameters (their weight loads ``B_i``, SPEC §6) [kg]."""
        return np.maximum(self.standard.reshape(-1, 10)[[0, 2, 4], 0], 0.0)

    def with_gravity(self, gravity: ArrayLike) -> IdentifiedModel:
        """The same parameters under another gravity vector (base frame) [m/s²].

        E.g. a mount other than the wall of SPEC §6. The torques use the standard parameters;
        for the roof and a tilted mount they still depend on the wall's base parameters only
        (the roof regressor vanishes on the null space of the wall's ``K`` to 1e-14,
        tests/test_identified_sizing.py), so a wall-mounted record predicts them.
        """
        g = tuple(float(v) for v in np.asarray(gravity, dtype=float).reshape(3))
        return replace(self, design=self.design.replace(gravity=g))

    @classmethod
    def from_design(
        cls, design: Design, variant: Variant = "full", per_joint: bool = False
    ) -> IdentifiedModel:
        """A design's own parameters written as an identified model (zero covariance).

        The nominal (or a known "true") mechanism in the identified form: standard parameters
        of its ``variant`` model, base parameters ``K π``, its SPEC §6 friction coefficients.
        ``variant="paper"`` gives massless rods, i.e. the default model of ``dynamics``,
        ``simulate`` and ``size``.
        """
        cc = RrsChainModel(design, "full")
        base = base_parameters(cc)
        pi = standard_parameters(RrsChainModel(design, variant).model)
        theta = coefficients_to_vector(FrictionCoefficients.from_design(design), per_joint)
        nb, nf = len(base.names), theta.size
        return cls(
            design=design, base_names=list(base.names), base_meanings=list(base.meanings),
            base_values=base.K @ pi, base_std=np.zeros(nb),
            friction_names=friction_names(per_joint), friction_values=theta,
            friction_std=np.zeros(nf), per_joint=per_joint,
            covariance=np.zeros((nb + nf, nb + nf)), standard=pi,
            fit={"source": f"design parameters ({variant} model), not identified"},
        )  # fmt: skip

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready content (what ``rrs-pin identify`` writes)."""
        names = standard_names(RrsChainModel(self.design, "full").model)
        return {
            "format": FORMAT,
            "design": self.design.to_dict(),
            "base_parameters": [
                {"name": n, "meaning": m, "value": float(v), "std": float(s)}
                for n, m, v, s in zip(
                    self.base_names,
                    self.base_meanings,
                    self.base_values,
                    self.base_std,
                    strict=True,
                )
            ],
            "friction": {
                "per_joint": self.per_joint,
                "parameters": [
                    {"name": n, "value": float(v), "std": float(s)}
                    for n, v, s in zip(
                        self.friction_names, self.friction_values, self.friction_std, strict=True
                    )
                ],
            },
            "covariance": self.covariance.tolist(),
            "standard_parameters": dict(zip(names, self.standard.tolist(), strict=True)),
            "unexcited_kept_nominal": list(self.fixed),
            "fit": self.fit,
        }

    @classmethod
    def from_dict(cls, data: Any) -> IdentifiedModel:
        """Inverse of :meth:`to_dict`.

        Raises:
            IdentificationDataError: when the content is not an identified model.
        """
        if not isinstance(data, dict):
            raise IdentificationDataError(
                f"not an rrs-pin identified model (a JSON object is needed, got a "
                f"{type(data).__name__})"
            )
        try:
            if data.get("format") == "rrs-pin identified chain model 1":
                what = data.get("design", {}).get("mechanism", "another mechanism")
                raise IdentificationDataError(
                    f"identified on {what}, not on the symmetric 3-RRS: --identified takes a "
                    "3-RRS identified model only (dynamics, simulate and size with an "
                    "identified model run on the 3-RRS closed forms)"
                )
            if data.get("format") != FORMAT:
                raise IdentificationDataError(
                    f"not an rrs-pin identified model (format {data.get('format')!r})"
                )
            design = Design.from_dict(data["design"])
            base = data["base_parameters"]
            fr = data["friction"]
            std_map = data["standard_parameters"]
            names = standard_names(RrsChainModel(design, "full").model)
            return cls(
                design=design,
                base_names=[b["name"] for b in base],
                base_meanings=[b["meaning"] for b in base],
                base_values=np.array([b["value"] for b in base], dtype=float),
                base_std=np.array([b["std"] for b in base], dtype=float),
                friction_names=[p["name"] for p in fr["parameters"]],
                friction_values=np.array([p["value"] for p in fr["parameters"]], dtype=float),
                friction_std=np.array([p["std"] for p in fr["parameters"]], dtype=float),
                per_joint=bool(fr["per_joint"]),
                covariance=np.array(data["covariance"], dtype=float),
                standard=np.array([std_map[n] for n in names], dtype=float),
                fixed=list(data.get("unexcited_kept_nominal", [])),
                fit=dict(data.get("fit", {})),
            )
        except (KeyError, TypeError, AttributeError, ValueError) as exc:
            if isinstance(exc, RrsPinError):
                raise
            what = f"missing key {exc}" if isinstance(exc, KeyError) else str(exc)
            raise IdentificationDataError(f"not a valid identified model: {what}") from None

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model as JSON, atomically."""
        write_text_atomic(Path(path), json.dumps(_plain(self.to_dict()), indent=1) + "\n")

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> IdentifiedModel:
        """Read a model written by :meth:`save`.

        Raises:
            IdentificationDataError: unreadable file, not an identified model, inconsistent
                with its own design, or not physical
                (:func:`check_identified_model`).
        """
        p = Path(path)
        try:
            data = json.loads(read_input_text(p))
        except (OSError, json.JSONDecodeError) as exc:
            raise IdentificationDataError(f"{p}: cannot read an identified model: {exc}") from None
        try:
            model = cls.from_dict(data)
        except IdentificationDataError as exc:
            raise IdentificationDataError(f"{p}: {exc}") from None
        check_identified_model(model, str(p))  # consistent with its design, and physical
        return model


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(float(obj)) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


# ----------------------------------------------------------------------------- prediction
def identified_dynamics(
    ident: IdentifiedModel,
    t: ArrayLike,
    x: ArrayLike,
    xd: ArrayLike,
    xdd: ArrayLike,
    friction: bool = True,
) -> DynamicsResult:
    """Inverse dynamics with an identified model (same result type as ``inverse_dynamics``).

    ``Q = W π`` with the identified standard parameters (``W π = W_b π_b``), reactions from
    ``λ = Λ π``, friction of SPEC §6 with the identified coefficients.
    """
    design = ident.design
    tt, xx, xxd, xxdd = _check_inputs(t, x, xd, xdd)
    mo = joint_motion(design, xx, xxd, xxdd)
    check_reachable(xx, mo)
    cc = ident.chain()
    reg = chain_regressor(cc, mo)
    pi = ident.standard
    q_in = reg.W @ pi
    vv, hh, force = reactions(design, reg, pi)
    if friction:
        loads = joint_loads(design, reg.u, vv, hh, ident.crank_masses())
        fr = friction_torques(design, reg, loads, ident.friction_coefficients())
    else:
        fr = FrictionResult.zeros((tt.size,))
    st = pinocchio_state(cc, mo)
    data = cc.model.createData()
    ke = np.array(
        [pin.computeKineticEnergy(cc.model, data, q, v) for q, v in zip(st.q, st.v, strict=True)]
    )
    pe = np.array([pin.computePotentialEnergy(cc.model, data, q) for q in st.q])
    return DynamicsResult(
        t=tt, x=xx, xd=xxd, xdd=xxdd, q=mo.q, qd=mo.qd, qdd=mo.qdd, u=mo.u, ud=mo.ud,
        udd=mo.udd, X=mo.x, Y=mo.y, gamma=mo.gamma, Q=q_in, Qf=fr.Qf, Qm=q_in + fr.Qf,
        V=vv, H=hh, reaction=force, friction=fr, kinetic_energy=ke, potential_energy=pe,
        model="identified", method="pinocchio", with_friction=bool(friction),
        friction_epsilon=design.friction.epsilon() if friction else None,
    )  # fmt: skip


def identified_trajectory_dynamics(
    ident: IdentifiedModel, traj: Trajectory, n: int = 201, friction: bool = True
) -> DynamicsResult:
    """:func:`identified_dynamics` at the ``n`` SPEC sample times of a trajectory."""
    t, mm = sample(traj, n)
    return identified_dynamics(ident, t, mm.x, mm.xd, mm.xdd, friction=friction)


def prediction_std(ident: IdentifiedModel, t: ArrayLike, x: ArrayLike, xd: ArrayLike,
                   xdd: ArrayLike) -> FloatArray:  # fmt: skip
    """Standard deviation of the predicted motor torques from the parameter covariance [N·m].

    ``σ_j(t) = √(a_jᵀ Σ a_j)`` with ``a_j`` the row of motor ``j`` of ``[W_b, Φ]`` (loads of
    the identified model) and ``Σ`` the identified covariance; (N, 3).
    """
    design = ident.design
    _, xx, xxd, xxdd = _check_inputs(t, x, xd, xdd)
    mo = joint_motion(design, xx, xxd, xxdd)
    check_reachable(xx, mo)
    cc = ident.chain()
    base = base_parameters(cc)
    if list(base.names) != list(ident.base_names):
        raise IdentificationDataError("the identified model's base parameters do not match")
    reg = chain_regressor(cc, mo)
    pi = ident.standard
    vv, hh, _ = reactions(design, reg, pi)
    loads = joint_loads(design, reg.u, vv, hh, np.maximum(pi.reshape(-1, 10)[[0, 2, 4], 0], 0.0))
    a = np.concatenate(
        [reg.W[..., base.independent], friction_regressor(design, reg, loads, ident.per_joint)],
        axis=-1,
    )
    return np.sqrt(np.maximum(np.einsum("nip,pq,niq->ni", a, ident.covariance, a), 0.0))


def physical_issues(model: IdentifiedModel) -> list[str]:
    """Every non-physical value of an identified model (friction, bodies), one line each:
    a negative friction coefficient, a body whose pseudo-inertia is not positive semidefinite
    (beyond rounding), whatever their standard deviations."""
    names = standard_names(RrsChainModel(model.design, "full").model)
    zero = np.zeros_like(model.friction_values)
    return friction_issues(model.friction_names, model.friction_values, zero) + standard_issues(
        names, model.standard
    )


def check_identified_model(model: IdentifiedModel, source: str) -> None:
    """Refuse an identified model that is inconsistent with its design or not physical.

    Consistent: parameter names, array shapes, and base parameters equal to ``K π`` of its
    standard parameters. Physical: :func:`physical_issues` finds nothing.

    Raises:
        IdentificationDataError: naming ``source`` and the first problem.
    """

    def fail(why: str) -> None:
        raise IdentificationDataError(f"{source}: {why}")

    cc = RrsChainModel(model.design, "full")
    base = base_parameters(cc)
    nb, nf = len(base.names), len(friction_names(model.per_joint))
    if list(model.base_names) != list(base.names):
        fail("its base parameter names are not those of its design")
    if list(model.friction_names) != friction_names(model.per_joint):
        fail("its friction names do not match its per_joint setting")
    shapes = {
        "base values": (model.base_values, (nb,)),
        "base std": (model.base_std, (nb,)),
        "friction values": (model.friction_values, (nf,)),
        "friction std": (model.friction_std, (nf,)),
        "covariance": (model.covariance, (nb + nf, nb + nf)),
        "standard parameters": (model.standard, (base.K.shape[1],)),
    }
    for what, (arr, shape) in shapes.items():
        if np.shape(arr) != shape:
            fail(f"{what} have shape {np.shape(arr)}, its design needs {shape}")
        if not np.all(np.isfinite(arr)):
            fail(f"{what} are not all finite")
    if np.any(model.base_std < 0.0) or np.any(model.friction_std < 0.0):
        fail("a standard deviation is negative")
    kpi = base.K @ model.standard
    tol = 1e-6 * max(1.0, float(np.max(np.abs(kpi))))
    k = int(np.argmax(np.abs(kpi - model.base_values)))
    if abs(float(kpi[k] - model.base_values[k])) > tol:
        fail(
            f"base parameter {base.names[k]} = {model.base_values[k]:.6g} is not the "
            f"{kpi[k]:.6g} of its standard parameters (K π): the file is inconsistent"
        )
    # Not physical: refused. identify() writes physically consistent parameters (friction
    # >= 0, every body's pseudo-inertia positive semidefinite: analysis.ident_physical), so a
    # file that is not physical was written by something else or edited.
    issues = physical_issues(model)
    if issues:
        fail(
            "not physical: " + "; ".join(issues) + " (identify writes physically consistent "
            "parameters: re-identify, rrs-pin identify)"
        )
