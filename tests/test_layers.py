"""The layers, checked by import-linter (contracts in pyproject.toml), and that a broken one is caught."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("mas", "envs", "trainers")


def lint(root: Path) -> subprocess.CompletedProcess:
    """``lint-imports`` on the checkout at ``root`` (its pyproject.toml, its packages first on the path)."""
    code = "import sys; from importlinter.cli import lint_imports; sys.exit(lint_imports(no_cache=True))"
    return subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True,
                          env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"}, timeout=120)


def test_every_import_contract_is_kept():
    out = lint(ROOT)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "6 kept, 0 broken" in out.stdout


@pytest.mark.parametrize("module, line, contract", [
    ("trainers/distributed/options.py", "from trainers.algorithms.gate import team", "the runner knows no algorithm"),
    ("mas/gate.py", "import torch", "the learning system knows nothing of physics, Ray or torch"),
    ("envs/field.py", "import mas", "trainers wires the games and the learning system"),
    ("trainers/games.py", "import trainers.config", "no import cycles inside trainers"),
    ("trainers/calibrate/fit.py", "from trainers.reproduce import claims",
     "the calibration's chooser never reads what is held out"),
])
def test_one_forbidden_import_breaks_its_contract(tmp_path, module, line, contract):
    for name in PACKAGES:
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    with open(tmp_path / module, "a", encoding="utf-8") as f:
        f.write(f"\n{line}  # the mutation\n")
    out = lint(tmp_path)
    assert out.returncode != 0
    assert verdicts(out.stdout) == {name: ("BROKEN" if name.startswith(contract) else "KEPT")
                                    for name in verdicts(lint(ROOT).stdout)}


def verdicts(stdout: str) -> dict[str, str]:
    """Contract name -> KEPT | BROKEN, from lint-imports' summary (names may wrap over lines)."""
    text = " ".join(stdout[stdout.index("Analyzed"):].split()[5:])   # after "Analyzed N files, M dependencies."
    out, name = {}, []
    for word in text.replace("-", " ").split():
        if word in ("KEPT", "BROKEN"):
            out[" ".join(name)] = word
            name = []
        elif word == "Contracts:":
            break
        else:
            name.append(word)
    return out
