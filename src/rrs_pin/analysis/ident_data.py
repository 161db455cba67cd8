"""Measured records for identification: CSV input, checks, zero-phase filtering, differentiation.

A record is a CSV with a header row and the columns ``t, q1, q2, q3, tau1, tau2, tau3``
(time [s], crank angles [rad], motor torques [N·m]; other names through a column map), at any
constant sample rate. Several records (each with its own clock) are processed separately and
stacked.

Processing of each record (:func:`prepare_records`), documented because the identified model
depends on it:

1. checks: the columns exist, values are numbers, time is strictly increasing, the rate is
   constant (a record with a varying rate is resampled by linear interpolation at its median
   rate, with a warning); a time gap larger than 5 median steps, or a row with a missing value,
   splits the record into segments (warning);
2. outliers: a Hampel filter (running median over 21 samples, threshold 10 robust standard
   deviations from the window's median absolute deviation) replaces isolated spikes of the
   angles and torques by the running median (warning with the count);
3. zero-phase low-pass: a Butterworth filter of order 4 at ``cutoff`` [Hz] (default 2 Hz)
   applied forward and backward (``scipy.signal.butter`` + ``filtfilt``, so no phase lag) to
   the main coordinates (step 4). The torques are used as measured by default: their noise
   stays white, and the Coulomb friction steps at every velocity reversal, which a low-pass
   would smear, stay in the data as in the model. With ``filter_torques`` they get the same
   low-pass (for motor currents with ripple) and are decimated (step 5);
4. kinematics: the direct geometric model of every crank triplet gives the main coordinates
   ``(α, β, Z)``; they are low-passed (step 3's filter: the main coordinates of a smooth motion
   are band-limited, the crank angles of the same motion carry harmonics of it) and
   differentiated twice by second-order central differences (``numpy.gradient``);
   :func:`~rrs_pin.mechanisms.rrs.kinematics.joint_motion` then gives every joint rate and
   acceleration consistently with the closure;
5. trimming: ``edge`` = 2 cutoff periods are dropped at both ends of each segment (filter and
   difference end effects); with ``filter_torques`` every ``k``-th sample is then kept,
   ``k = ⌊f_s / (2 cutoff)⌋`` ("parallel decimation"), so that the residual of the filtered
   torques stays close to white and the least-squares covariances remain meaningful.
"""

from __future__ import annotations

import csv
import io
import math
import os
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rrs_pin.analysis.budget import require
from rrs_pin.core.exceptions import RrsPinError
from rrs_pin.core.inputs import read_input_text
from rrs_pin.mechanisms.rrs.design import Design
from rrs_pin.mechanisms.rrs.geometry import dgm_array

__all__ = [
    "COLUMNS",
    "IdentificationDataError",
    "IdentificationWarning",
    "PreparedData",
    "Record",
    "parse_column_map",
    "prepare_records",
    "prepare_with_dgm",
    "read_record",
    "record_columns",
]

FloatArray = NDArray[np.float64]

COLUMNS = ("t", "q1", "q2", "q3", "tau1", "tau2", "tau3")
"""Columns a measurement CSV must provide (SI units)."""

MIN_SAMPLES = 50
_GAP_FACTOR = 5.0
_HAMPEL_WINDOW = 21
_HAMPEL_K = 10.0


class IdentificationDataError(RrsPinError, ValueError):
    """A measurement file cannot be used (the message names the file and the problem)."""


class IdentificationWarning(UserWarning):
    """A measurement problem that was handled (gap, outliers, resampling, weak excitation)."""


@dataclass(frozen=True, eq=False)
class Record:
    """One measured record: time (N,) [s], crank angles (N, 3) [rad], motor torques (N, 3) [N·m]."""

    t: FloatArray
    q: FloatArray
    tau: FloatArray
    name: str = "record"


def record_columns(n: int = 3) -> tuple[str, ...]:
    """Standard columns of a record of ``n`` actuated joints: ``t, q1..qn, tau1..taun``."""
    return ("t", *(f"q{i + 1}" for i in range(n)), *(f"tau{i + 1}" for i in range(n)))


def parse_column_map(text: str | None, names: Sequence[str] = COLUMNS) -> dict[str, str]:
    """``"t=time,q1=enc1"`` → ``{"t": "time", "q1": "enc1"}`` (standard name = file name).

    Raises:
        IdentificationDataError: on a malformed entry or an unknown standard name.
    """
    out: dict[str, str] = {}
    if not text:
        return out
    for item in text.split(","):
        if "=" not in item:
            raise IdentificationDataError(f"column map entry {item!r} is not NAME=COLUMN")
        key, val = (s.strip() for s in item.split("=", 1))
        if key not in names:
            raise IdentificationDataError(
                f"column map: unknown name {key!r} (the names are {', '.join(names)})"
            )
        out[key] = val
    return out


def read_record(
    path: str | os.PathLike[str],
    columns: Mapping[str, str] | None = None,
    actuated: Sequence[str] | None = None,
) -> Record:
    """Read a measurement CSV (header row; empty cells or ``nan`` are missing values).

    Args:
        columns: file column of a standard name (:func:`record_columns`).
        actuated: the actuated joint names of a mechanism (None: the 3-RRS's ``q1..q3``):
            its angle (or position) columns are ``q1..qn`` or the joint names, its efforts
            ``tau1..taun`` or ``tau_<joint>``.

    Raises:
        IdentificationDataError: unreadable file, missing columns, non-numbers, too few rows,
            time not strictly increasing.
        MemoryLimitExceeded: a file too large to parse within the memory limit.
    """
    p = Path(path)
    try:
        text = read_input_text(p)
    except OSError as exc:
        raise IdentificationDataError(f"{p}: cannot read: {exc.strerror or exc}") from None
    lines = text.count("\n") + 1
    require("record_row", lines, f"reading {p} ({lines} rows)", "split the record or decimate it")
    rows = list(csv.reader(io.StringIO(text)))
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise IdentificationDataError(f"{p}: the file is empty")
    header = [h.strip() for h in rows[0]]
    names = COLUMNS if actuated is None else record_columns(len(actuated))
    cmap = {k: (columns or {}).get(k, k) for k in names}
    if actuated is not None:
        n = len(actuated)
        for i, joint in enumerate(actuated):  # the joint names, when the file uses them
            for std, alias in ((f"q{i + 1}", joint), (f"tau{i + 1}", f"tau_{joint}")):
                if std not in (columns or {}) and std not in header and alias in header:
                    cmap[std] = alias
        extra = [h for h in header if h not in cmap.values() and _is_effort_or_angle(h)]
        if extra:
            raise IdentificationDataError(
                f"{p}: column(s) {', '.join(extra)} beyond the {n} actuated joints "
                f"{', '.join(actuated)} of the mechanism: a record has t, one angle (or "
                f"position) and one effort column per actuated joint ({', '.join(names)}, or "
                "the joint names and tau_<joint>)"
            )
    missing = [
        f"{k}" + (f" (as {v!r})" if v != k else "") for k, v in cmap.items() if v not in header
    ]
    if missing:
        raise IdentificationDataError(
            f"{p}: missing column(s) {', '.join(missing)}; found {', '.join(header)} "
            "(map other names with --columns t=time,q1=...)"
        )
    idx = [header.index(cmap[k]) for k in names]
    values = np.full((len(rows) - 1, len(names)), np.nan)
    for i, row in enumerate(rows[1:]):
        for j, col in enumerate(idx):
            cell = row[col].strip() if col < len(row) else ""
            if cell == "" or cell.lower() == "nan":
                continue
            try:
                values[i, j] = float(cell)
            except ValueError:
                raise IdentificationDataError(
                    f"{p}: row {i + 2}, column {cmap[names[j]]!r}: not a number: {cell!r}"
                ) from None
    if values.shape[0] < MIN_SAMPLES:
        raise IdentificationDataError(
            f"{p}: too short: {values.shape[0]} samples (at least {MIN_SAMPLES} are needed)"
        )
    t = values[:, 0]
    if not np.all(np.isfinite(t)):
        raise IdentificationDataError(f"{p}: row {int(np.argmax(~np.isfinite(t))) + 2}: no time")
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        k = int(np.argmax(dt <= 0.0))
        raise IdentificationDataError(
            f"{p}: time is not strictly increasing at row {k + 3} (t = {float(t[k + 1]):.10g} s "
            f"after {float(t[k]):.10g} s)"
        )
    na = (len(names) - 1) // 2
    return Record(t, values[:, 1 : 1 + na].copy(), values[:, 1 + na :].copy(), str(p))


def _is_effort_or_angle(name: str) -> bool:
    """A header of the ``q<k>`` / ``tau<k>`` / ``tau_<joint>`` form."""
    for stem in ("q", "tau"):
        if name.startswith(stem) and name[len(stem) :].isdigit():
            return True
    return name.startswith("tau_")


# ----------------------------------------------------------------------------- processing
@dataclass(frozen=True, eq=False)
class PreparedData:
    """Filtered, differentiated and decimated samples of all records, stacked.

    Attributes:
        t: times (N,) [s] (each segment on its own clock).
        segment: segment index of each sample (N,).
        x, xd, xdd: main coordinates and derivatives (N, 3).
        q: filtered crank angles (N, 3) [rad]; tau: filtered motor torques (N, 3) [N·m].
        cutoff: low-pass cutoff [Hz]; rates: sample rate of each segment [Hz];
        decimation: the kept-sample step of each segment.
        notes: what was handled (gaps, outliers, resampling), one line each.
    """

    t: FloatArray
    segment: NDArray[np.int64]
    x: FloatArray
    xd: FloatArray
    xdd: FloatArray
    q: FloatArray
    tau: FloatArray
    cutoff: float
    rates: tuple[float, ...]
    decimation: tuple[int, ...]
    notes: tuple[str, ...]

    @property
    def n_samples(self) -> int:
        """Number of kept samples."""
        return int(self.t.shape[0])


def _note(notes: list[str], text: str) -> None:
    notes.append(text)
    warnings.warn(text, IdentificationWarning, stacklevel=3)


def _segments(rec: Record, notes: list[str]) -> list[tuple[FloatArray, FloatArray, FloatArray]]:
    t, q, tau = rec.t, rec.q, rec.tau
    finite = np.all(np.isfinite(q), axis=1) & np.all(np.isfinite(tau), axis=1)
    if not np.all(finite):
        _note(notes, f"{rec.name}: {int(np.sum(~finite))} row(s) with missing values dropped")
    dt_med = float(np.median(np.diff(t)))
    breaks = np.zeros(t.size, dtype=bool)
    breaks[1:] = np.diff(t) > _GAP_FACTOR * dt_med
    for k in np.flatnonzero(breaks):
        _note(notes, f"{rec.name}: gap of {t[k] - t[k - 1]:.6g} s at t = {t[k - 1]:.6g} s: split")
    breaks |= np.concatenate([[False], ~finite[:-1] & finite[1:]])
    seg_id = np.cumsum(breaks)
    out = []
    for s in np.unique(seg_id):
        sel = (seg_id == s) & finite
        if np.sum(sel) >= 2:
            out.append((t[sel], q[sel], tau[sel]))
    return out


def _uniform(
    t: FloatArray, y: FloatArray, name: str, notes: list[str]
) -> tuple[FloatArray, FloatArray, float]:
    dt = np.diff(t)
    dt_med = float(np.median(dt))
    if float(np.max(np.abs(dt - dt_med))) <= 1e-3 * dt_med:
        return t, y, 1.0 / dt_med
    n = math.floor((t[-1] - t[0]) / dt_med) + 1
    tu = t[0] + dt_med * np.arange(n)
    yu = np.column_stack([np.interp(tu, t, y[:, j]) for j in range(y.shape[1])])
    _note(notes, f"{name}: varying sample rate resampled at {1.0 / dt_med:.6g} Hz")
    return tu, yu, 1.0 / dt_med


def _hampel(y: FloatArray, name: str, notes: list[str]) -> FloatArray:
    """Hampel filter: a value further than K robust deviations from its window's median."""
    from numpy.lib.stride_tricks import sliding_window_view

    h = _HAMPEL_WINDOW // 2
    if y.shape[0] <= _HAMPEL_WINDOW:
        return y
    pad = np.pad(y, ((h, h), (0, 0)), mode="edge")
    win = sliding_window_view(pad, _HAMPEL_WINDOW, axis=0)  # (N, C, W)
    med = np.median(win, axis=-1)
    mad = np.median(np.abs(win - med[..., None]), axis=-1)
    scale = 1.4826 * mad + 1e-12 * (1.0 + np.abs(med))
    bad = np.abs(y - med) > _HAMPEL_K * scale
    if np.any(bad):
        _note(notes, f"{name}: {int(np.sum(bad))} outlier value(s) replaced by the running median")
    return np.where(bad, med, y)


def prepare_records(
    design: Design,
    records: Sequence[Record],
    cutoff: float = 2.0,
    filter_torques: bool = False,
) -> PreparedData:
    """Filter, differentiate, trim and decimate records (steps 1-5 of the module docstring).

    Args:
        design: the 3-RRS (for the direct geometric model).
        records, cutoff, filter_torques: as :func:`prepare_with_dgm`.
    """

    def dgm(q: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        sol = dgm_array(design, q, tol=1e-11)
        return np.column_stack([sol.alpha, sol.beta, sol.z]), np.asarray(sol.converged)

    return prepare_with_dgm(dgm, records, cutoff, filter_torques)


def prepare_with_dgm(
    dgm: Callable[[FloatArray], tuple[FloatArray, NDArray[np.bool_]]],
    records: Sequence[Record],
    cutoff: float = 2.0,
    filter_torques: bool = False,
) -> PreparedData:
    """:func:`prepare_records` of any mechanism, given its direct geometric model.

    Args:
        dgm: actuated values (N, n) → main coordinates (N, m) and a converged mask (N,),
            along a record (a solver may warm-start from the previous sample).
        records: measured records.
        cutoff: low-pass cutoff [Hz]; must be below 0.4 × every sample rate.
        filter_torques: low-pass the torques too and decimate (else torques as measured,
            every sample kept).

    Raises:
        IdentificationDataError: a record too short after splitting and trimming, a rate too
            low for the cutoff, or crank angles the mechanism cannot assemble.
        MemoryLimitExceeded: records whose preparation and fit would exceed the memory limit
            (:mod:`rrs_pin.analysis.budget`).
    """
    from scipy import signal

    if not (math.isfinite(cutoff) and cutoff > 0.0):
        raise IdentificationDataError(f"the cutoff must be a positive frequency, got {cutoff!r}")
    rows = sum(len(rec.t) for rec in records)
    require(  # the preparation and the fit that follows, estimated before either runs
        "identification",
        rows,
        f"the identification of {rows} samples",
        "decimate the records (a lower rate) or identify from fewer of them",
    )
    notes: list[str] = []
    parts: list[tuple[FloatArray, ...]] = []
    rates: list[float] = []
    steps: list[int] = []
    short: list[str] = []
    for rec in records:
        for ts, qs, taus in _segments(rec, notes):
            ts, y, fs = _uniform(ts, np.hstack([qs, taus]), rec.name, notes)
            if cutoff >= 0.4 * fs:
                raise IdentificationDataError(
                    f"{rec.name}: sample rate {fs:.6g} Hz is too low for the {cutoff:.6g} Hz "
                    "cutoff (need rate > 2.5 cutoff; lower --cutoff)"
                )
            edge = math.ceil(2.0 * fs / cutoff)
            need = 2 * edge + MIN_SAMPLES
            if ts.size < need:
                short.append(
                    f"{rec.name}: too short: a segment of {ts.size} samples at {fs:.6g} Hz, "
                    f"need at least {need} (2 cutoff periods are trimmed at each end)"
                )
                _note(notes, short[-1] + ": skipped")
                continue
            y = _hampel(y, rec.name, notes)
            na = rec.q.shape[1]
            x_raw, converged = dgm(y[:, :na])
            if not np.all(converged):
                k = int(np.argmax(~converged))
                raise IdentificationDataError(
                    f"{rec.name}: the crank angles at t = {ts[k]:.6g} s do not assemble the "
                    "mechanism (direct geometric model did not converge): check the angle "
                    "zero and sign (SPEC §2) and the units (rad)"
                )
            b, a = signal.butter(4, cutoff, fs=fs)
            x = signal.filtfilt(b, a, x_raw, axis=0)
            qf = signal.filtfilt(b, a, y[:, :na], axis=0)
            tauf = signal.filtfilt(b, a, y[:, na:], axis=0) if filter_torques else y[:, na:]
            dt = 1.0 / fs
            xd = np.gradient(x, dt, axis=0, edge_order=2)
            xdd = np.gradient(xd, dt, axis=0, edge_order=2)
            step = max(1, int(fs // (2.0 * cutoff))) if filter_torques else 1
            keep = slice(edge, ts.size - edge, step)
            seg = np.full(ts[keep].size, len(parts), dtype=float)
            parts.append((ts[keep], seg, x[keep], xd[keep], xdd[keep], qf[keep], tauf[keep]))
            rates.append(fs)
            steps.append(step)
    if not parts:
        raise IdentificationDataError(short[0] if short else "no usable segment in the records")
    cat = [np.concatenate([p[k] for p in parts]) for k in range(7)]
    return PreparedData(
        cat[0], cat[1].astype(np.int64), cat[2], cat[3], cat[4], cat[5], cat[6],
        float(cutoff), tuple(rates), tuple(steps), tuple(notes),
    )  # fmt: skip
