"""The package finds its assets from a checkout and from an installed wheel's layout."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from kitchen_sim.core import paths

ROOT = Path(__file__).resolve().parents[1]


def test_checkout_layout_finds_the_top_level_assets():
    assert paths.assets_dir() == ROOT / "assets"
    assert (paths.assets_dir() / "robot" / "robot.urdf").is_file()


def test_wheel_layout_finds_assets_inside_the_package(tmp_path, monkeypatch):
    package = tmp_path / "site-packages" / "kitchen_sim"
    (package / "assets" / "robot").mkdir(parents=True)
    monkeypatch.setattr(paths, "_PACKAGE_DIR", package)
    assert paths.assets_dir() == package / "assets"


def test_missing_assets_are_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "_PACKAGE_DIR", tmp_path / "kitchen_sim")
    with pytest.raises(FileNotFoundError, match="assets not found"):
        paths.assets_dir()


def test_the_wheel_maps_assets_into_the_package_and_ships_every_subpackage():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    assert config["package-dir"]["kitchen_sim.assets"] == "assets"
    packages = set(config["packages"])
    on_disk = {".".join(p.parent.relative_to(ROOT).parts) for p in ROOT.glob("kitchen_sim/**/__init__.py")}
    on_disk |= {".".join(p.parent.relative_to(ROOT).parts) for p in ROOT.glob("agent/**/__init__.py")}
    assert on_disk <= packages, on_disk - packages
    patterns = config["package-data"]["kitchen_sim.assets"]
    suffixes = {p.suffix for p in (ROOT / "assets").rglob("*") if p.is_file()}
    assert suffixes <= {"." + pattern.rsplit(".", 1)[-1] for pattern in patterns}, suffixes


def test_the_simulator_needs_no_torch_and_training_is_the_train_extra():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert not any(dep.startswith("torch") for dep in project["dependencies"])
    assert any(dep.startswith("torch") for dep in project["optional-dependencies"]["train"])


_BLOCKER = """
import sys
BLOCKED = {blocked!r}
class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
sys.meta_path.insert(0, Blocker())
import importlib.util
importlib.util.find_spec = (lambda real: lambda name, *a: None if name.split(".")[0] in BLOCKED
                            else real(name, *a))(importlib.util.find_spec)
"""


def _without(code: str, tmp_path: Path, blocked: tuple[str, ...] = ("torch",)) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", _BLOCKER.format(blocked=blocked) + code], capture_output=True,
                          text=True, cwd=tmp_path, timeout=300)


def test_kitchen_sim_imports_makes_and_steps_an_env_with_torch_absent(tmp_path):
    done = _without("""
import gymnasium, kitchen_sim
from kitchen_sim.cli import main
env = gymnasium.make("KitchenSim/GrabApple-v0")
env.reset(seed=0)
for a in range(12):
    env.step(a)
assert main(["plan", "grab-apple", "--json"]) == 0
assert "torch" not in sys.modules
print("stepped")
""", tmp_path)
    assert done.returncode == 0, done.stderr
    assert "stepped" in done.stdout


@pytest.mark.parametrize("argv", [["train", "--kitchens", "grab-apple", "--out", "run"], ["evaluate", "run"]])
def test_the_learners_commands_say_what_to_install_without(tmp_path, argv):
    done = _without(f"""
from kitchen_sim.cli import main
raise SystemExit(main({argv!r}))
""", tmp_path)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "needs PyTorch" in lines[0] and "kitchen-sim[train]" in lines[0], done.stderr
    assert "download.pytorch.org/whl/cpu" in lines[0]
    assert not (tmp_path / "run").exists()


def test_ci_runs_exactly_the_readmes_test_command():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()
    assert f"```bash\n{ci[-1]}\n```" in readme, ci[-1]
    assert "pip install \".[train]\" && kitchen-sim train" in readme


def test_training_without_tqdm_says_what_to_install(tmp_path):
    done = _without("""
from kitchen_sim.cli import main
raise SystemExit(main(["train", "--kitchens", "grab-apple", "--out", "run"]))
""", tmp_path, blocked=("tqdm",))
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and "needs tqdm" in lines[0], done.stderr
    assert "kitchen-sim[train]" in lines[0] and not (tmp_path / "run").exists()


def test_bench_refuses_the_learner_before_it_times_the_env(tmp_path):
    done = _without("""
import kitchen_sim.cli.bench
def timed(*args, **kwargs):
    raise SystemExit(99)  # the env benchmark ran before the refusal
kitchen_sim.cli.bench.run_env_bench = timed
from kitchen_sim.cli import main
raise SystemExit(main(["bench", "--steps", "100", "--learner-steps", "10"]))
""", tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and "needs PyTorch" in lines[0], done.stderr
