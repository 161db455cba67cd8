"""Refresh constraints.txt: resolve the README's extras afresh in a clean venv and pin them."""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXTRAS = "dev,sun,mujoco,synthesis,docs,codegen,leo,interval,ident"
HEADER = """\
# Versions the test suite passes with, used by the README's install (pip -c) and .ci/run.
# The package's own dependency ranges (pyproject.toml) stay open for other environments.
# Regenerate with: python scripts/refresh_lock.py   (then run the tests before committing)
"""


def pins(freeze: str) -> list[str]:
    """The `name==version` lines of a `pip freeze`, without the package itself, sorted by name."""
    keep = []
    for line in freeze.splitlines():
        line = line.strip()
        if not line or line.startswith(("#", "-e ")) or "==" not in line:
            continue
        name = line.split("==", 1)[0]
        if name.lower().replace("_", "-") == "rrs-pin":
            continue
        keep.append(line)
    return sorted(keep, key=lambda s: s.split("==", 1)[0].lower())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=ROOT / "constraints.txt")
    parser.add_argument("--freeze", type=Path, help="pin from this `pip freeze` output instead")
    args = parser.parse_args()
    if args.freeze is not None:
        freeze = args.freeze.read_text()
    else:
        with tempfile.TemporaryDirectory() as tmp:
            venv = Path(tmp) / "venv"
            subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
            pip = str(venv / "bin" / "pip")
            subprocess.run([pip, "install", "-q", "-e", f"{ROOT}[{EXTRAS}]"], check=True)
            freeze = subprocess.run(
                [pip, "freeze"], check=True, capture_output=True, text=True
            ).stdout
    lines = pins(freeze)
    tmp_out = args.out.with_suffix(".tmp")
    tmp_out.write_text(HEADER + "\n".join(lines) + "\n")
    tmp_out.replace(args.out)
    print(f"{len(lines)} pins written to {args.out}")


if __name__ == "__main__":
    main()
