"""Mechanical energy of the mechanism and the energy balance of a computed motion."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rrs_pin.analysis.projected_dynamics import FloatArray
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.geometry import leg_frames
from rrs_pin.mechanisms.rrs.kinematics import JointMotion, cross3
from rrs_pin.mechanisms.rrs.masses import RrsMassData, mass_data
from rrs_pin.mechanisms.rrs.urdf import Variant

__all__ = [
    "EnergyBalance",
    "mechanism_energy",
]


# ----------------------------------------------------------------------------- energy
def mechanism_energy(
    design: Design,
    motion: JointMotion,
    model: Variant = "paper",
    masses: RrsMassData | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Kinetic and potential energy of the moving bodies at every sample [J].

    From the body velocities and heights, with the masses, centres of mass and inertias of
    the Pinocchio model (``masses``; default: the model of ``design`` and ``model``): the
    platform, the cranks (about ``B_i``) and the rods (``ω = u̇ n_i``; massless in the paper
    model). The potential energy is ``−Σ m g · p_G`` (zero at the base centre).
    """
    ms = mass_data(design, model) if masses is None else masses
    g = np.asarray(design.gravity, dtype=float)
    rot = motion.rotation
    rho = rot @ ms.platform_com
    v_g = motion.velocity + cross3(motion.omega, rho)
    w_b = np.einsum("...ji,...j->...i", rot, motion.omega)
    ke = 0.5 * ms.platform_mass * np.sum(v_g**2, axis=-1) + 0.5 * np.einsum(
        "...i,ij,...j->...", w_b, ms.platform_inertia, w_b
    )
    pe = -ms.platform_mass * ((motion.position + rho) @ g)
    e_r, e_t = leg_frames(design)
    big_l = design.L
    q, u = motion.q, motion.u
    g_r, g_z = e_r @ g, g[2]  # (3,), scalar
    ke = ke + 0.5 * np.sum(ms.crank_inertia * motion.qd**2, axis=-1)
    # crank centre: B + c_x x(q) + c_y y(q), x(q) = −cos q e_r + sin q e_z, y = ∂x/∂q
    cx, cy = ms.crank_com[:, 0], ms.crank_com[:, 1]
    sq, cq = np.sin(q), np.cos(q)
    rho_c = design.R - cx * cq + cy * sq
    z_c = cx * sq + cy * cq
    g_t = e_t @ g  # along the joint axes n_i = e_t,i (a constant part of the energy)
    pe = pe - np.sum(ms.crank_mass * (g_r * rho_c + g_z * z_c + g_t * ms.crank_com[:, 2]), axis=-1)
    if np.any(ms.rod_mass > 0.0):
        m_r = ms.rod_mass
        rx, ry = ms.rod_com[:, 0], ms.rod_com[:, 1]
        su, cu = np.sin(u), np.cos(u)
        rho_r = design.R - big_l * cq - rx * cu + ry * su
        z_r = big_l * sq + rx * su + ry * cu
        vr = big_l * sq * motion.qd + (rx * su + ry * cu) * motion.ud
        vz = big_l * cq * motion.qd + (rx * cu - ry * su) * motion.ud
        ke = ke + np.sum(0.5 * m_r * (vr**2 + vz**2) + 0.5 * ms.rod_inertia * motion.ud**2, axis=-1)
        pe = pe - np.sum(m_r * (g_r * rho_r + g_z * z_r + g_t * ms.rod_com[:, 2]), axis=-1)
    return ke, pe


def _cumulative_integral(y: FloatArray, t: FloatArray) -> FloatArray:
    """``∫_{t_0}^{t_j} y dt`` at every sample (cumulative Simpson where scipy has it)."""
    from scipy import integrate

    if y.shape[0] < 2:
        return np.zeros_like(y)
    if y.shape[0] >= 3 and hasattr(integrate, "cumulative_simpson"):
        return np.asarray(integrate.cumulative_simpson(y, x=t, axis=0, initial=0.0))
    return np.asarray(integrate.cumulative_trapezoid(y, x=t, axis=0, initial=0.0))


class EnergyBalance(NamedTuple):
    """Work of the drive torques against the mechanism's energy along a sampled motion.

    Attributes:
        work: ``∫ Q·q̇ dt`` from the first sample, (N,) [J].
        delta_energy: ``ΔKE + ΔPE`` from the first sample, (N,) [J].
        residual: ``max_j |work − delta_energy|`` [J].
        relative: ``residual`` over ``∫ |Q·q̇| dt`` (the gross work), [-].
        friction_work: ``∫ Q_f·q̇ dt`` over the whole motion [J].
        dissipated: energy dissipated by the nine joints, ``∫ Σ P_j dt`` [J].
        friction_residual: ``|friction_work − dissipated|`` [J].
    """

    work: FloatArray
    delta_energy: FloatArray
    residual: float
    relative: float
    friction_work: float
    dissipated: float
    friction_residual: float
