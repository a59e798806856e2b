"""The package's shape: layers whose imports point one way, no import cycles, and a lint-clean tree."""

import subprocess
import sys
from pathlib import Path

from importlinter.cli import lint_imports

ROOT = Path(__file__).resolve().parents[1]


def test_import_contracts_hold(capsys):
    # The contracts live in pyproject.toml: the simulator's layers, no import of the learner, no cycles.
    code = lint_imports(config_filename=str(ROOT / "pyproject.toml"), no_cache=True)
    report = capsys.readouterr().out
    assert code == 0, report[-4000:]
    assert "0 broken" in report


def test_ruff_is_clean():
    result = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(ROOT)],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout[-3000:]


def test_the_command_line_starts_without_the_heavy_optional_packages():
    # Only the commands that draw, compile or train load these (each a function-local import).
    code = ("import sys, kitchen_sim.cli as cli; cli.build_parser(); "
            "print(sorted(m for m in ('matplotlib', 'torch', 'trimesh', 'imageio') if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.stdout.strip() == "[]", result.stderr[-2000:]
