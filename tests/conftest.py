"""Shared fixtures."""

from __future__ import annotations

import numpy as np
import pytest

from rrs_pin import Design, RrsChainModel, igm_array


@pytest.fixture(scope="session")
def design() -> Design:
    return Design.paper()


@pytest.fixture(scope="session")
def chain() -> RrsChainModel:
    return RrsChainModel(Design.paper())


@pytest.fixture(scope="session")
def ident_experiment(tmp_path_factory):
    """The synthetic identification experiment of tests/test_identification.py, built once.

    A hidden true mechanism (tests/ident_synthetic.py) measured along an optimised exciting
    trajectory at 200 Hz with noise, written as ``meas.csv`` and identified on the nominal
    design. Returns ``{"nominal", "truth", "excitation", "result", "folder", "csv"}``.
    """
    import warnings

    from rrs_pin.analysis.excitation import design_excitation
    from rrs_pin.analysis.ident_data import IdentificationWarning, prepare_records, read_record
    from rrs_pin.analysis.identification import identify

    from .ident_synthetic import csv_text, measure, true_design

    nominal = Design.paper()
    truth = true_design()
    ex = design_excitation(nominal, period=5.0, periods=10, max_evaluations=400, starts=2, seed=0)
    t, q, tau, _ = measure(truth, ex.trajectory, seed=0)
    folder = tmp_path_factory.mktemp("ident")
    path = folder / "meas.csv"
    path.write_text(csv_text(t, q, tau))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        data = prepare_records(nominal, [read_record(path)])
    res = identify(nominal, data)
    return {"nominal": nominal, "truth": truth, "excitation": ex, "result": res, "folder": folder,
            "csv": path}  # fmt: skip


@pytest.fixture(scope="session")
def c_exports(tmp_path_factory):
    """``c_exports(name)``: family ``name``'s C export, compiled once per session and loaded
    (``tests.test_export_c.Exported``), shared by tests/test_export_c.py and the README's
    figures."""
    from .test_export_c import export_and_load

    cache: dict = {}

    def get(name: str):
        if name not in cache:
            cache[name] = export_and_load(name, tmp_path_factory.mktemp(f"export_{name}"))
        return cache[name]

    return get


def random_reachable_poses(design: Design, n: int, seed: int = 0, ideal: bool = False):
    """n random poses (alpha, beta, Z) valid for the IGM (real joints by default)."""
    rng = np.random.default_rng(seed)
    m = 30 * n
    al = rng.uniform(-0.7, 0.7, m)
    be = rng.uniform(-0.7, 0.7, m)
    zz = rng.uniform(0.5, design.z_max_paper, m)
    ok = np.flatnonzero(igm_array(design, al, be, zz).valid(ideal=ideal))[:n]
    assert len(ok) == n, "not enough reachable samples"
    return np.stack([al[ok], be[ok], zz[ok]], axis=-1)
