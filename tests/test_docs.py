"""The documentation users learn from stays true.

- the MkDocs site builds with warnings as errors (broken links and anchors, docstrings that do
  not parse, a page missing from the navigation), and the strictness itself is tested;
- every module of the package is on an API page;
- the loop-file reference lists exactly the keys the reader accepts, with its defaults; every
  example of it loads and closes, and its commands run;
- every column a command writes is in the CSV glossary, with the unit of its units file.
"""

from __future__ import annotations

import importlib.util
import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rrs_pin.cli import main
from rrs_pin.core.chain import ClosedChainModel
from rrs_pin.core.exceptions import InvalidLoopFile
from rrs_pin.core.loops import load_loops

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
MODELS = ROOT / "models" / "urdf"


def _has_mkdocs() -> bool:
    return all(importlib.util.find_spec(m) is not None for m in ("mkdocs", "mkdocstrings"))


def _mkdocs_build(config: Path, site: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(config),
         "-d", str(site)],
        capture_output=True, text=True, cwd=config.parent, timeout=600,
    )  # fmt: skip


# ----------------------------------------------------------------------------- the site
@pytest.mark.skipif(not _has_mkdocs(), reason="mkdocs is not installed (pip install '.[docs]')")
def test_docs_build_strict(tmp_path):
    site = tmp_path / "site"
    out = _mkdocs_build(ROOT / "mkdocs.yml", site)
    assert out.returncode == 0, out.stdout + out.stderr
    core = (site / "api" / "core" / "index.html").read_text()
    assert 'id="rrs_pin.core.chain.ClosedChainModel"' in core  # generated from the docstrings
    api = (site / "api" / "index.html").read_text()
    import rrs_pin

    for name in rrs_pin._EXPORTS:  # the public-names table is generated from the package
        assert f"<code>{name}</code>" in api, name
    examples = (site / "examples" / "index.html").read_text()
    for script in sorted((ROOT / "examples").glob("*.py")):
        assert script.name in examples, script.name
    for guide in ("tracker-designer", "own-robot", "identification"):
        assert (site / "guides" / guide / "index.html").is_file()
    # offline: no page loads a script or a style sheet from the network
    for page in site.rglob("*.html"):
        text = page.read_text()
        assert not re.search(r'<(script|link)[^>]+(src|href)="(https?:)?//', text), page


@pytest.mark.skipif(not _has_mkdocs(), reason="mkdocs is not installed (pip install '.[docs]')")
def test_strict_build_fails_on_a_broken_anchor(tmp_path):
    """Negative control: the validation settings of mkdocs.yml turn a broken anchor into an
    error (without it, a renamed heading or API object would leave dead links)."""
    import yaml

    validation = yaml.safe_load((ROOT / "mkdocs.yml").read_text())["validation"]
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "index.md").write_text("# Home\n\n[dead](other.md#no-such-heading)\n")
    (tmp_path / "docs" / "other.md").write_text("# Other\n\n## A heading\n")
    config = tmp_path / "mkdocs.yml"
    config.write_text(
        yaml.safe_dump({"site_name": "t", "theme": {"name": "mkdocs"}, "validation": validation})
    )
    out = _mkdocs_build(config, tmp_path / "site")
    assert out.returncode != 0
    assert "no-such-heading" in out.stdout + out.stderr
    (tmp_path / "docs" / "index.md").write_text("# Home\n\n[alive](other.md#a-heading)\n")
    assert _mkdocs_build(config, tmp_path / "site").returncode == 0


def _modules() -> set[str]:
    out = set()
    for path in (ROOT / "src").rglob("*.py"):
        parts = path.relative_to(ROOT / "src").with_suffix("").parts
        if parts[-1] == "__init__" or any(p.startswith("_") for p in parts):
            continue  # packages re-export; private modules are not API
        if parts[1] == "cli":
            continue  # the command line is documented by its --help and the guides
        out.add(".".join(parts))
    return out


def test_every_module_is_on_an_api_page():
    documented = set()
    for page in (DOCS / "api").glob("*.md"):
        documented |= set(re.findall(r"^::: (\S+)", page.read_text(), re.M))
    assert _modules() - documented == set(), "modules missing from docs/api/*.md"
    assert documented - _modules() == set(), "docs/api/*.md names modules that do not exist"


def test_every_page_is_in_the_navigation():
    nav = (ROOT / "mkdocs.yml").read_text()
    pages = {str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md")}
    assert {p for p in pages if p not in nav} == set()


# ----------------------------------------------------------------------------- loop files
LOOP_DOC = (DOCS / "loop-file.md").read_text()


def _key_table() -> dict[str, list[str]]:
    table = LOOP_DOC.split("## Keys", 1)[1].split("\n\n", 2)[1]
    rows = {}
    for line in table.splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split(" | ")]
        rows[cells[0].strip("`")] = cells
    return rows


def test_loop_file_reference_lists_exactly_the_readers_keys():
    with pytest.raises(InvalidLoopFile) as err:
        load_loops("name_mot: [a]\nno_such_key: 1\n")
    known = set(re.findall(r"'(\w+)'", str(err.value).split("known:", 1)[1]))
    assert "closed_loop" in known and "name_mot" in known  # the message was parsed
    assert set(_key_table()) == known


def test_loop_file_documented_defaults():
    rows = _key_table()
    spec = load_loops("name_mot: [crank_joint]\n")
    assert f"`{spec.end_effector}`" == rows["end_effector"][2]
    documented = rows["main_coordinates"][2].strip("`[]").split(", ")
    assert list(spec.main_coordinates) == documented
    assert spec.closures == () and rows["closed_loop"][2].startswith("`[]`")
    assert spec.joint_overrides == () and rows["joint_type"][2] == "`[]`"
    assert spec.home == () and rows["home"][2].startswith("`{}`")
    assert spec.cones == () and rows["cones"][2].startswith("`[]`")
    assert spec.closing_types == () and rows["mask"][2].startswith("`[]`: no mask")
    assert spec.friction is None and rows["friction"][2].startswith("none: a frictionless robot")
    declared = load_loops("name_mot: [B1]\nfriction: {joints: {B1: {c: 0.1}}}\n").friction
    assert f"`eps` inside: `{declared.eps}`" in rows["friction"][2]
    assert declared.joint("B1").mu == 0.0 and declared.joint("B1").s == 0.0
    assert "`mu`, `s`: `0`" in rows["friction"][2]
    assert spec.gravity is None  # the model's gravity: a URDF's [0, 0, -9.81]
    assert "`[0, 0, -9.81]` for a URDF" in rows["gravity"][2]
    chain = ClosedChainModel.from_urdf(MODELS / "fourbar.urdf")  # its yaml gives gravity
    urdf_only = ClosedChainModel.from_urdf(
        MODELS / "fourbar.urdf",
        loops=(MODELS / "fourbar.yaml").read_text().replace("gravity: [0.0, -9.81, 0.0]\n", ""),
    )
    assert np.allclose(chain.model.gravity.linear, [0, -9.81, 0])
    assert np.allclose(urdf_only.model.gravity.linear, [0, 0, -9.81])


EXAMPLES = re.findall(r"<!-- example: (.+?) -->\n```\w+\n(.*?)```", LOOP_DOC, re.S)


def _write_examples(folder: Path) -> dict[str, Path]:
    """Save every example block under the name its marker gives; returns kind -> file."""
    (folder / "models").symlink_to(ROOT / "models")
    files = {}
    for marker, text in EXAMPLES:
        kind, robot, name, *renames = marker.split()
        if kind == "onshape":
            urdf = (ROOT / robot).read_text()
            for rename in renames:
                old, new = rename.split("=")
                urdf = re.sub(rf'"{old}"', f'"{new}"', urdf)
            (folder / "robot.urdf").write_text(urdf)
        (folder / name).write_text(text)
        files[kind if kind != "urdf" else Path(robot).stem] = folder / name
    return files


def test_loop_file_examples_load_and_close(tmp_path):
    assert len(EXAMPLES) == 6
    files = _write_examples(tmp_path)
    # the 3-RRS example is the shipped loop file, as the page says
    assert load_loops(files["rrs_paper"]) == load_loops(MODELS / "rrs_paper.yaml")
    paper = ClosedChainModel.from_urdf(MODELS / "rrs_paper.urdf", loops=files["rrs_paper"])
    data = paper.create_data()
    assert paper.dgm(data, [1.5, 1.6, 1.55]).residual < 1e-10
    # the four-bar three ways: URDF + loop file, its MJCF, the onshape-to-robot renaming
    urdf = ClosedChainModel.from_urdf(MODELS / "fourbar.urdf", loops=files["fourbar"])
    mjcf = ClosedChainModel.from_mjcf(files["mjcf"], loops=files["mjcf-loops"])
    onshape = ClosedChainModel.from_urdf(tmp_path / "robot.urdf")  # robot.yaml beside it
    assert len(onshape.spec.closures) == 1
    assert {onshape.spec.closures[0].frame_a, onshape.spec.closures[0].frame_b} == {
        "closing_knee_1",
        "closing_knee_2",
    }
    masked = ClosedChainModel.from_urdf(MODELS / "fourbar.urdf", loops=files["masked"])
    assert masked.chain_model.n_rows == 2 and urdf.chain_model.n_rows == 3
    rockers = []
    for chain in (urdf, mjcf, onshape, masked):
        d = chain.create_data()
        sol = chain.dgm(d, [0.5])
        assert sol.residual < 1e-10
        rockers.append(chain.pose(d, sol.q))
    assert np.allclose(rockers[0], rockers[1], atol=1e-9)
    assert np.allclose(rockers[0], rockers[2], atol=1e-9)
    assert np.allclose(rockers[0], rockers[3], atol=1e-9)


def test_loop_file_mjcf_example_is_what_the_command_writes(tmp_path):
    block = next(text for marker, text in EXAMPLES if marker.startswith("mjcf "))
    assert (
        main(["--robot", str(MODELS / "fourbar.urdf"), "mjcf", "--out", str(tmp_path / "f.xml")])
        == 0
    )
    assert (tmp_path / "f.xml").read_text() == block


def test_loop_file_commands_run(tmp_path, monkeypatch, capsys):
    _write_examples(tmp_path)
    monkeypatch.chdir(tmp_path)
    blocks = re.findall(r"```bash\n(.*?)```", LOOP_DOC, re.S)
    commands = [line for block in blocks for line in block.strip().splitlines()]
    assert len(commands) >= 4
    for command in commands:
        argv = shlex.split(command)
        assert argv[0] == "rrs-pin"
        assert main(argv[1:]) == 0, command
    (tmp_path / "robot.yaml").unlink()
    assert main(["--robot", "robot.urdf", "dgm", "0.5"]) == 2
    err = capsys.readouterr().err
    assert "found closing_* frame pairs but no loop file beside robot.urdf" in err


# ----------------------------------------------------------------------------- CSV glossary
GLOSSARY = (DOCS / "csv-columns.md").read_text()


def _glossary_units() -> dict[str, str]:
    """Column name (as written in the first cell) -> its unit cell."""
    out = {}
    for line in GLOSSARY.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split(" | ")]
        if len(cells) == 3 and cells[0].startswith("`"):
            for name in re.findall(r"`([^`]+)`", cells[0]):
                out[name] = cells[1]
    return out


def _generic(column: str, joints: tuple[str, ...], coordinates: tuple[str, ...]) -> list[str]:
    """The names the glossary may list a column under, most specific first."""
    names = [column]
    if column in coordinates:
        names.append("<coordinate>")
    m = re.fullmatch(r"(q|qd|qdd|Q|Qf|Qm)_(.+)", column)
    if m and m.group(2) in joints:
        names.append(f"{m.group(1)}_<joint>")
    m = re.fullmatch(r"f_(.+)_([xyz])", column)
    if m:
        names.append(f"f_<frame>_{m.group(2)}")
    names.append(re.sub(r"^f\d+_", "f<k>_", re.sub(r"(?<=[A-Za-z])\d+$", "<i>", column)))
    return names


def _check_columns(path: Path, joints=(), coordinates=()) -> list[str]:
    header = path.read_text().splitlines()[0].split(",")
    units = _glossary_units()
    missing = []
    for column in header:
        names = [n for n in _generic(column, tuple(joints), tuple(coordinates)) if n in units]
        if not names:
            missing.append(column)
    assert missing == [], f"{path.name}: columns not in docs/csv-columns.md"
    sidecar = path.with_suffix(".units.json")
    if sidecar.exists():  # the units the program writes are the glossary's
        for column, unit in json.loads(sidecar.read_text()).items():
            name = next(n for n in _generic(column, joints, coordinates) if n in units)
            documented = units[name].replace("²", "^2")
            assert unit in documented, f"{column}: {unit!r} written, {units[name]!r} documented"
    return header


def test_csv_glossary_covers_every_column(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cad, fourbar = str(MODELS / "rrs_cad.urdf"), str(MODELS / "fourbar.urdf")
    (tmp_path / "pose.csv").write_text("t,alpha,beta,Z\n0,0,0,0.85\n1,0.05,0,0.85\n2,0,0,0.85\n")
    (tmp_path / "rocker.csv").write_text("t,rocker_joint\n0,1.8\n1,1.9\n2,1.8\n")
    runs = {
        "d.csv": ["dynamics", "--law", "2", "--samples", "5"],
        "c.csv": ["--robot", cad, "dynamics", "--law", "2", "--samples", "5"],
        "cm.csv": ["--robot", cad, "dynamics", "--motion", "pose.csv"],
        "fm.csv": ["--robot", fourbar, "dynamics", "--motion", "rocker.csv"],
        "p.csv": ["--mechanism", "3prs", "dynamics", "--law", "2", "--samples", "5"],
        "s.csv": ["simulate", "--law", "2", "--samples", "5"],
        "sc.csv": ["--robot", cad, "simulate", "--law", "2", "--samples", "5"],
        "e.csv": ["excite", "--periods", "1", "--evaluations", "10", "--harmonics", "2"],
    }
    for name, argv in runs.items():
        assert main([*argv, "--out", name]) == 0, argv
    assert (
        main(["sun", "--lat", "45", "--lon", "7", "--date", "2026-06-21", "--csv", "day.csv"]) == 0
    )
    assert main(["workspace", "--z", "0.8", "--csv", "w.csv", "--out", "w.png"]) == 0
    for name in (*runs, "day.csv", "w.csv"):
        _check_columns(tmp_path / name, ("B1", "B2", "B3", "crank_joint"), ("rocker_joint",))
    assert (tmp_path / "fm.units.json").exists()  # the units check above ran
    # synthesize: front.csv is k, file, the variables, the objectives, the margins
    from rrs_pin.apps.synthesis_bounds import OPTIONAL_VARIABLES, VARIABLES
    from rrs_pin.apps.synthesis_problem import CONSTRAINTS, OBJECTIVES

    front = ["k", "file", *VARIABLES, *OPTIONAL_VARIABLES, *(o.name for o in OBJECTIVES)]
    front += [f"margin_{c}" for c in CONSTRAINTS]
    section = GLOSSARY.split("## Synthesis front", 1)[1].split("\n## ", 1)[0]
    assert [c for c in front if f"`{c}`" not in section] == []


def test_glossary_lists_the_input_columns():
    from rrs_pin.analysis.calibration import POINTING_COLUMNS
    from rrs_pin.analysis.ident_data import COLUMNS

    section = GLOSSARY.split("## Files you give to rrs-pin", 1)[1]
    identify = next(line for line in section.splitlines() if line.startswith("| `identify"))
    calibrate = next(line for line in section.splitlines() if line.startswith("| `calibrate"))
    assert all(f"`{c}`" in identify for c in COLUMNS)
    assert all(f"`{c}`" in calibrate for c in POINTING_COLUMNS)
