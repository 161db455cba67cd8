"""Figures of the identification: measured and fitted motor torques, residuals."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from rrs_pin.viz.figures import pyplot, save_figure

__all__ = ["plot_residuals"]


def plot_residuals(result: Any, path: str | os.PathLike[str]) -> Path:
    """Per motor: measured torque, identified and nominal models (top), residuals (bottom).

    Samples are drawn against their index (records have their own clocks). ``result``: an
    :class:`~rrs_pin.analysis.identification.IdentificationResult` or any result with the
    same ``t``, ``tau``, ``tau_fit`` and ``tau_nominal`` (one column per actuator).
    """
    plt = pyplot()
    n = result.tau.shape[1]
    fig, axes = plt.subplots(2, n, figsize=(4 * n, 6), sharex=True, squeeze=False)
    k = np.arange(result.t.size)
    for i in range(n):
        ax = axes[0, i]
        ax.plot(k, result.tau[:, i], color="0.6", lw=0.8, label="measured")
        ax.plot(
            k, result.tau_nominal[:, i], color="tab:red", lw=1.0, ls="--", label="nominal model"
        )
        ax.plot(k, result.tau_fit[:, i], color="tab:blue", lw=1.0, label="identified model")
        ax.set_title(f"motor {i + 1}")
        ax.set_ylabel("torque [N·m]")
        r = result.tau[:, i] - result.tau_fit[:, i]
        axes[1, i].plot(k, r, color="tab:blue", lw=0.6)
        axes[1, i].set_ylabel("residual [N·m]")
        axes[1, i].set_xlabel("sample")
        axes[1, i].set_title(f"RMS {np.sqrt(np.mean(r**2)):.3g} N·m")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path, dpi=110)
