"""``kitchen-sim scene new|validate|build|show`` through the real command line entry point."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from kitchen_sim.authoring.builder import to_toml
from kitchen_sim.authoring.compiler import compile_files
from kitchen_sim.authoring.spec import load_spec
from kitchen_sim.cli import main
from kitchen_sim.core.paths import assets_dir
from kitchen_sim.scenes import KITCHEN_NAMES, spec_path


@pytest.fixture(autouse=True)
def _private_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))


def run_json(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict]:
    code = main([*argv, "--json"])
    return code, json.loads(capsys.readouterr().out)


def tree(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def new_spec(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    out = tmp_path / "my.toml"
    assert main(["scene", "new", "my-kitchen", "--out", str(out)]) == 0
    capsys.readouterr()
    return out


def test_new_writes_a_template_that_validates_and_plans(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = new_spec(tmp_path, capsys)
    assert tomllib.loads(spec.read_text())["name"] == "my-kitchen"
    assert spec.read_text().count("\n# ") > 10, "the template explains its fields"
    code, doc = run_json(capsys, "scene", "validate", str(spec))
    assert code == 0 and doc == {"spec": str(spec), "valid": True, "problems": [], "optimal_actions": doc[
        "optimal_actions"]}
    assert doc["optimal_actions"] > 0
    assert main(["plan", str(spec)]) == 0


def test_new_refuses_to_overwrite_and_bad_names(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = new_spec(tmp_path, capsys)
    spec.write_text("# mine\n")
    assert main(["scene", "new", "other", "--out", str(spec)]) == 2
    assert "exists" in capsys.readouterr().err and spec.read_text() == "# mine\n"
    assert main(["scene", "new", "other", "--out", str(spec), "--overwrite"]) == 0
    assert 'name = "other"' in spec.read_text()
    assert main(["scene", "new", 'bad"name', "--out", str(tmp_path / "b.toml")]) == 2
    assert "kitchen name" in capsys.readouterr().err and not (tmp_path / "b.toml").exists()


def test_new_defaults_to_name_dot_toml(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    code, doc = run_json(capsys, "scene", "new", "kit")
    assert code == 0 and doc == {"spec": "kit.toml", "name": "kit"} and (tmp_path / "kit.toml").is_file()


def test_validate_reports_every_problem_with_its_field_and_exits_2(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    spec = new_spec(tmp_path, capsys)
    data = tomllib.loads(spec.read_text())
    data["robot"]["start"] = [2.6, 1.5]
    data["objects"][2]["position"] = [1.45, 1.0, 1.0]
    data["task"][0]["object"] = "Potato"
    spec.write_text(to_toml(data))
    code, doc = run_json(capsys, "scene", "validate", str(spec))
    assert code == 2 and doc["valid"] is False
    assert {p["field"] for p in doc["problems"]} == {"robot.start", "objects[2].position", "task[0].object"}
    assert all(set(p) == {"field", "message", "severity"} for p in doc["problems"])
    data["task"][0]["object"] = "Apple"
    spec.write_text(to_toml(data))
    assert main(["scene", "validate", str(spec), "--no-plan"]) == 2
    out = capsys.readouterr().out.splitlines()
    assert any("error: robot.start:" in line for line in out)
    assert any("error: objects[2].position:" in line and "floats" in line for line in out)
    assert out[-1].endswith("invalid (2 errors, 0 warnings)")
    data["robot"]["start"] = [1.5, 1.5]
    spec.write_text(to_toml(data))
    assert main(["scene", "validate", str(spec), "--no-plan"]) == 2
    assert capsys.readouterr().out.splitlines()[-1].endswith("invalid (1 error, 0 warnings)")


def test_validate_structural_problems_and_unreadable_files(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('version = 1\nname = "x"\nlamp = 1\n[room]\noutline = [[0, 0], [2, 0], [2, 2], [0, 2]]\n'
                   '[robot]\nstart = [1, 1]\n[[furniture]]\nid = "s"\nkind = "sofa"\n')
    code, doc = run_json(capsys, "scene", "validate", str(bad))
    assert code == 2
    assert {p["field"] for p in doc["problems"]} == {"lamp", "task", "furniture[0].kind"}
    code, doc = run_json(capsys, "scene", "validate", str(tmp_path / "missing.toml"))
    assert code == 2 and doc["valid"] is False and "cannot read" in doc["problems"][0]["message"]


def test_build_is_byte_identical_and_refuses_to_overwrite(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = new_spec(tmp_path, capsys)
    code, first = run_json(capsys, "scene", "build", str(spec), "--out", str(tmp_path / "a"))
    assert code == 0 and "scene.json" in first["files"] and "fridge.urdf" in first["files"]
    assert main(["scene", "build", str(spec), "--out", str(tmp_path / "b")]) == 0
    assert tree(tmp_path / "a") == tree(tmp_path / "b")
    assert sorted(tree(tmp_path / "a")) == first["files"]
    before = tree(tmp_path / "a")
    assert main(["scene", "build", str(spec), "--out", str(tmp_path / "a")]) == 2
    assert "exists" in capsys.readouterr().err
    code, again = run_json(capsys, "scene", "build", str(spec), "--out", str(tmp_path / "a"), "--overwrite")
    assert code == 0 and again["sha256"] == first["sha256"] and tree(tmp_path / "a") == before


def test_failed_build_leaves_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = new_spec(tmp_path, capsys)
    text = spec.read_text().replace('on = "counter-1"\ncenter = [0.4, 3.7]', 'on = "ghost"\ncenter = [0.4, 3.7]')
    spec.write_text(text)
    assert main(["scene", "build", str(spec), "--out", str(tmp_path / "out")]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "furniture[1].on" in lines[0] and "nothing built" in lines[0], lines
    assert not (tmp_path / "out").exists()
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "cache") == ["my.toml"]


def test_build_will_not_replace_a_directory_that_is_not_a_scene(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    spec = new_spec(tmp_path, capsys)
    precious = tmp_path / "home"
    precious.mkdir()
    (precious / "notes.txt").write_text("keep")
    assert main(["scene", "build", str(spec), "--out", str(precious), "--overwrite"]) == 2
    assert "not a scene directory" in capsys.readouterr().err and (precious / "notes.txt").read_text() == "keep"


def test_show_draws_a_png_with_the_plan(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = new_spec(tmp_path, capsys)
    code, doc = run_json(capsys, "scene", "show", str(spec), "--out", str(tmp_path / "map.png"))
    assert code == 0 and doc["optimal_actions"] > 0 and doc["reachable_cells"] > 50
    assert (tmp_path / "map.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["scene", "show", str(spec), "--out", str(tmp_path / "map.jpg")]) == 2
    # An existing map is kept unless --overwrite says otherwise, as every other output is.
    drawn = (tmp_path / "map.png").read_bytes()
    capsys.readouterr()
    assert main(["scene", "show", str(spec), "--out", str(tmp_path / "map.png"), "--no-plan"]) == 2
    assert "map.png exists (pass --overwrite to replace it)" in capsys.readouterr().err
    assert (tmp_path / "map.png").read_bytes() == drawn
    assert main(["scene", "show", str(spec), "--out", str(tmp_path / "map.png"), "--no-plan", "--overwrite"]) == 0
    assert (tmp_path / "map.png").read_bytes() != drawn  # drawn without the plan's path


@pytest.mark.parametrize("name", KITCHEN_NAMES)
def test_bundled_kitchens_rebuild_byte_identically(name: str) -> None:
    """The committed ``assets/kitchens/<name>/`` is exactly what the spec compiles to."""
    path = spec_path(name)
    files = compile_files(load_spec(path), path.read_bytes())
    committed = tree(assets_dir() / "kitchens" / name)
    assert sorted(files) == sorted(committed)
    changed = [rel for rel in files if files[rel] != committed[rel]]
    assert not changed, f"rebuild with: kitchen-sim scene build {path} --out assets/kitchens/{name} --overwrite"


@pytest.mark.parametrize(("edit", "field"), [
    (lambda data: data["task"][0].update(action="ToggleObjectOn"), "task[0].action: ToggleObjectOn needs a toggleable"),
    (lambda data: data["robot"].update(start=[2.6, 1.5]), "robot.start: [2.6, 1.5] is off the 0.25 m grid"),
])
@pytest.mark.parametrize("command", [["plan"], ["record", "--planner", "--out", "{tmp}/ep.json", "--kitchen"],
                                     ["train", "--episodes", "1", "--out", "{tmp}/run", "--kitchens"]])
def test_commands_refuse_a_spec_that_fails_the_static_checks_naming_the_spec(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], edit, field, command) -> None:
    # Before, the planner searched 400,000 states for a task no object can do, and an off-grid start
    # was reported against the compiled manifest in the cache.
    spec = new_spec(tmp_path, capsys)
    data = tomllib.loads(spec.read_text())
    edit(data)
    spec.write_text(to_toml(data))
    assert main([part.format(tmp=tmp_path) for part in command] + [str(spec)]) == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 1 and errors[0].startswith(f"kitchen-sim: error: {spec}: {field}"), errors
    assert sorted(p.name for p in tmp_path.iterdir()) == ["my.toml"]  # no cache entry, episode or run


def test_a_task_override_no_object_can_do_is_refused():
    from kitchen_sim.env.kitchen_env import KitchenEnv

    with pytest.raises(ValueError, match=r"task\[0\]: ToggleObjectOn\(Apple\) needs a toggleable Apple"):
        KitchenEnv("grab-apple", task=[("ToggleObjectOn", "Apple")])
