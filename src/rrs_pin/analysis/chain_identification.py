"""Dynamic identification of any mechanism from its actuated angles and efforts.

The estimation is the 3-RRS's (:func:`rrs_pin.analysis.identification.fit_parameters`: loads
and parameters iterated, each actuator's rows weighted by its residual σ, Newey-West
covariances, unexcited parameters kept nominal, the physically consistent model of
:mod:`rrs_pin.analysis.ident_physical`) on the regressors of the mechanism's own chain
(:mod:`rrs_pin.analysis.chain_ident`). The records are prepared as the 3-RRS's
(:func:`rrs_pin.analysis.ident_data.prepare_with_dgm`) with the mechanism's direct geometric
model.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rrs_pin.analysis.chain_ident import (
    chain_base_parameters,
    chain_friction_model,
    chain_parameter_scale,
    chain_regressor,
    chain_standard_names,
    chain_states,
    nominal_parameters,
)
from rrs_pin.analysis.ident_data import PreparedData, Record, prepare_with_dgm
from rrs_pin.analysis.identification import FitProblem, check_moving, fit_parameters
from rrs_pin.atomic import write_text_atomic
from rrs_pin.core.model import as_model
from rrs_pin.mechanisms.interface import Mechanism

__all__ = [
    "CHAIN_FORMAT",
    "ChainIdentificationResult",
    "IdentifiedChainModel",
    "identify_mechanism",
    "predict_efforts",
    "prepare_mechanism_records",
]

FloatArray = NDArray[np.float64]
CHAIN_FORMAT = "rrs-pin identified chain model 1"
"""The ``format`` of an identified model of a mechanism other than the symmetric 3-RRS."""


@dataclass(frozen=True, eq=False)
class IdentifiedChainModel:
    """An identified model of a mechanism: the fields of
    :class:`~rrs_pin.analysis.identified_model.IdentifiedModel`, with the mechanism's
    description in place of a 3-RRS design.

    Attributes:
        mechanism: what it was identified on (name, robot file, actuated joints, main
            coordinates).
        standard_names: names of the standard parameters (``link.param``).
    """

    mechanism: dict[str, Any]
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
    standard_names: list[str]
    fixed: list[str] = field(default_factory=list)
    fit: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready content, with the keys of the 3-RRS's identified model (``design``
        holds the mechanism's description)."""
        return {
            "format": CHAIN_FORMAT,
            "design": self.mechanism,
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
            "standard_parameters": dict(
                zip(self.standard_names, self.standard.tolist(), strict=True)
            ),
            "unexcited_kept_nominal": list(self.fixed),
            "fit": self.fit,
        }

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model as JSON, atomically."""
        write_text_atomic(Path(path), json.dumps(_plain(self.to_dict()), indent=1) + "\n")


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


@dataclass(frozen=True, eq=False)
class ChainIdentificationResult:
    """The identified model and the data it was fitted on (as the 3-RRS's result)."""

    model: IdentifiedChainModel
    t: FloatArray
    segment: NDArray[np.int64]
    tau: FloatArray
    tau_fit: FloatArray
    tau_nominal: FloatArray


def describe(mech: Mechanism) -> dict[str, Any]:
    """The ``design`` entry of an identified chain model."""
    return {
        "mechanism": mech.name,
        "robot": str(getattr(mech.chain, "source", "")),
        "actuated": list(mech.actuated),
        "main_coordinates": list(mech.coordinates),
        "effort_units": list(mech.effort_units),
    }


def mechanism_dgm(mech: Mechanism) -> Any:
    """The direct geometric model of a record's samples: the mechanism's closed forms when it
    has them, else Newton warm-started from the previous sample (the branch of the first,
    the home assembly branch)."""
    if mech.closed_form:

        def dgm_closed(q: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
            sol = mech.dgm(q)
            return np.asarray(sol.x, dtype=float), np.asarray(sol.converged, dtype=bool)

        return dgm_closed
    chain = mech.chain

    def dgm_path(q: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        from rrs_pin.core.exceptions import RrsPinError

        n = q.shape[0]
        x = np.full((n, mech.n_coordinates), np.nan)
        ok = np.zeros(n, dtype=bool)
        data = chain.create_data()
        first = mech.dgm(q[:1])
        if not bool(first.converged[0]):
            return x, ok
        prev = np.asarray(first.configuration[0], dtype=float)
        for k in range(n):
            try:
                sol = chain.dgm(data, q[k], q_guess=prev, steps=1)
            except RrsPinError:
                return x, ok
            prev = sol.q
            x[k] = chain.pose(data, sol.q)
            ok[k] = True
        return x, ok

    return dgm_path


def prepare_mechanism_records(
    mech: Mechanism, records: Sequence[Record], cutoff: float = 2.0, filter_torques: bool = False
) -> PreparedData:
    """:func:`~rrs_pin.analysis.ident_data.prepare_records` on any mechanism."""
    return prepare_with_dgm(mechanism_dgm(mech), records, cutoff, filter_torques)


def identify_mechanism(
    mech: Mechanism,
    data: PreparedData,
    per_joint: bool = False,
    max_iter: int = 30,
    tol: float = 1e-9,
    rtol: float = 1e-3,
) -> ChainIdentificationResult:
    """Identify base inertial and friction parameters of any mechanism from prepared records.

    Args:
        mech: the nominal mechanism (its chain's inertias and its friction are the nominal
            values).
        data: :func:`prepare_mechanism_records` of its records.
        per_joint: friction coefficients per joint and closure instead of per class.
        max_iter, tol, rtol: as :func:`rrs_pin.analysis.identification.identify`.

    Raises:
        IdentificationDataError: a static record, loops that do not close, too few samples.
    """
    configuration, v, a = chain_states(mech, data.x, data.xd, data.xdd)
    model = as_model(mech.chain)
    check_moving(data, v[:, model.actuated_v])
    fric = chain_friction_model(mech, per_joint)
    base = chain_base_parameters(mech)
    pi_nom = nominal_parameters(mech)
    reg = chain_regressor(mech, configuration, v, a, fric)
    names = chain_standard_names(model)
    prob = FitProblem(
        w_b=reg.W[..., base.independent],
        phi_of=lambda pi: reg.friction_regressor(fric, np.asarray(pi, dtype=float)),
        base=base,
        pi_nom=pi_nom,
        scale=chain_parameter_scale(model, pi_nom),
        theta_nom=fric.theta_nom,
        friction_names=fric.names,
        standard_names=names,
        qd=reg.qd,
    )
    out = fit_parameters(prob, data, max_iter, tol, rtol)
    nb = len(base.names)
    ident = IdentifiedChainModel(
        mechanism=describe(mech),
        base_names=list(base.names),
        base_meanings=list(base.meanings),
        base_values=out.values[:nb].copy(),
        base_std=out.std[:nb].copy(),
        friction_names=list(fric.names),
        friction_values=out.values[nb:].copy(),
        friction_std=out.std[nb:].copy(),
        per_joint=per_joint,
        covariance=out.covariance,
        standard=out.standard,
        standard_names=names,
        fixed=out.fixed,
        fit=out.fit,
    )
    return ChainIdentificationResult(ident, data.t, data.segment, data.tau, out.tau_fit,
                                     out.tau_nominal)  # fmt: skip


def predict_efforts(
    mech: Mechanism,
    ident: IdentifiedChainModel,
    x: FloatArray,
    xd: FloatArray,
    xdd: FloatArray,
) -> FloatArray:
    """Actuated efforts (N, n) of an identified model along a main-coordinate motion:
    ``W π + Φ(F(π)) θ`` with its standard parameters and friction."""
    configuration, v, a = chain_states(mech, x, xd, xdd)
    fric = chain_friction_model(mech, ident.per_joint)
    reg = chain_regressor(mech, configuration, v, a, fric)
    return np.asarray(
        reg.W @ ident.standard
        + reg.friction_regressor(fric, ident.standard) @ ident.friction_values
    )
