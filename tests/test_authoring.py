"""The scripted-authoring API: the builder gives the spec a hand-written TOML gives, and the example kitchen works."""

from __future__ import annotations

import dataclasses
import importlib.util
import tomllib
from pathlib import Path
from types import ModuleType

import pytest

from kitchen_sim.authoring.builder import Kitchen, template, to_toml
from kitchen_sim.authoring.spec import SceneSpec, load_spec, spec_from_dict
from kitchen_sim.core.errors import SpecError
from kitchen_sim.scenes import KITCHEN_NAMES, spec_path

ROOT = Path(__file__).resolve().parent.parent


def unsourced(spec: SceneSpec) -> SceneSpec:
    return dataclasses.replace(spec, source=None)


def template_kitchen() -> Kitchen:
    """The `scene new` template, written with the builder."""
    return (
        Kitchen("tpl", "Pick up the apple on the counter.")
        .room([(0, 0), (4.5, 0), (4.5, 4.0), (0, 4.0)], wall_height=2.5, wall_thickness=0.1)
        .robot((2.5, 1.5), heading=90)
        .task("PickupObject", "Apple")
        .counter(center=(1.2, 3.7), size=(2.4, 0.6, 0.9), facing="south")
        .coffee_machine(on="counter-1", center=(0.4, 3.7), facing="south", id="coffee-machine")
        .fridge(center=(3.9, 3.6), size=(0.8, 0.7, 1.8), facing="south", hinge="left", id="fridge")
        .light_switch(wall=3, at=2.0, height=1.2, id="light-switch")
        .table(center=(1.25, 1.0), id="table")
        .object("Apple", id="apple", on="counter-1", at=(0.6, 0.05))
        .object("Egg", id="egg", inside="fridge")
        .object("Bowl", id="bowl", position=(1.45, 1.0, 0.75))
    )


def test_builder_gives_the_spec_of_the_hand_written_template(tmp_path: Path) -> None:
    path = tmp_path / "tpl.toml"
    path.write_text(template("tpl"))
    assert template_kitchen().spec() == unsourced(load_spec(path))


def test_builder_to_toml_to_load_spec_round_trip(tmp_path: Path) -> None:
    kitchen = template_kitchen()
    path = kitchen.save(tmp_path / "k.toml")
    assert unsourced(load_spec(path)) == kitchen.spec()
    assert tomllib.loads(path.read_text()) == kitchen.to_dict()


@pytest.mark.parametrize("name", KITCHEN_NAMES)
def test_bundled_specs_round_trip_through_the_builder(name: str) -> None:
    spec = load_spec(spec_path(name))
    text = Kitchen.from_spec(spec).to_toml()
    assert spec_from_dict(tomllib.loads(text)) == unsourced(spec)


def test_automatic_ids_number_each_kind_and_type() -> None:
    data = (Kitchen("ids").counter((1, 1)).counter((2, 1)).garbage_can((3, 1))
            .object("SaltShaker", on="counter-1").object("SaltShaker", on="counter-2").to_dict())
    assert [f["id"] for f in data["furniture"]] == ["counter-1", "counter-2", "garbage-can-1"]
    assert [o["id"] for o in data["objects"]] == ["salt-shaker-1", "salt-shaker-2"]


def test_only_given_fields_are_written() -> None:
    data = Kitchen("min").room([(0, 0), (2, 0), (2, 2), (0, 2)]).robot((1, 1)).counter((1, 1.7)).to_dict()
    assert data["room"] == {"outline": [[0, 0], [2, 0], [2, 2], [0, 2]]}
    assert data["robot"] == {"start": [1, 1]}
    assert data["furniture"] == [{"id": "counter-1", "kind": "counter", "center": [1, 1.7]}]


def test_to_toml_keeps_awkward_strings_and_comments() -> None:
    kitchen = (Kitchen("quote", 'a "tricky"\\ line\nand é, tab\t, del\x7f').room([(0, 0), (3, 0), (3, 3), (0, 3)])
               .robot((1, 1)).task("PickupObject", "Apple")
               .counter((1.5, 2.7), facing="south", comment="North wall\nsecond line")
               .object("Apple", on="counter-1", comment="the goal"))
    text = kitchen.to_toml(header="header line")
    assert text.startswith("# header line\n")
    assert "# North wall\n# second line\n[[furniture]]" in text and "# the goal\n[[objects]]" in text
    assert tomllib.loads(text) == kitchen.to_dict()


def test_to_toml_refuses_values_toml_cannot_hold() -> None:
    with pytest.raises(ValueError, match="finite"):
        to_toml({"name": "x", "room": {"wall_height": float("nan")}})
    with pytest.raises(ValueError, match="cannot write NoneType"):
        to_toml({"name": None})


def test_save_checks_structure_and_writes_nothing_when_malformed(tmp_path: Path) -> None:
    bad = Kitchen("bad").room([(0, 0), (2, 0), (2, 2), (0, 2)]).robot((1, 1)).furniture("sofa", center=(1, 1))
    with pytest.raises(SpecError) as caught:
        bad.save(tmp_path / "bad.toml")
    assert {p.field for p in caught.value.problems} >= {"furniture[0].kind", "task"}  # type: ignore[attr-defined]
    assert not (tmp_path / "bad.toml").exists()
    good = template_kitchen()
    good.save(tmp_path / "k.toml")
    with pytest.raises(FileExistsError):
        good.save(tmp_path / "k.toml", overwrite=False)


def test_json_save_round_trips(tmp_path: Path) -> None:
    kitchen = template_kitchen()
    assert unsourced(load_spec(kitchen.save(tmp_path / "k.json"))) == kitchen.spec()


def test_builder_build_matches_scene_build_of_the_saved_file(tmp_path: Path) -> None:
    from kitchen_sim.cli import main

    kitchen = template_kitchen()
    built = kitchen.build(tmp_path / "a")
    saved = kitchen.save(tmp_path / "k.toml")
    assert main(["scene", "build", str(saved), "--out", str(tmp_path / "b")]) == 0
    files_a = sorted(p.relative_to(built) for p in built.rglob("*") if p.is_file())
    files_b = sorted(p.relative_to(tmp_path / "b") for p in (tmp_path / "b").rglob("*") if p.is_file())
    assert files_a == files_b
    assert all((built / f).read_bytes() == (tmp_path / "b" / f).read_bytes() for f in files_a)


def load_example() -> ModuleType:
    path = ROOT / "examples" / "l_shaped_kitchen.py"
    spec = importlib.util.spec_from_file_location("l_shaped_kitchen", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_example_script_writes_the_committed_spec_which_validates_and_plans(tmp_path: Path,
                                                                            capsys: pytest.CaptureFixture[str]) -> None:
    example = load_example()
    out = tmp_path / "l.toml"
    assert example.main(["--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "valid (0 warnings, optimal plan" in printed and "ToggleObjectOff" in printed
    committed = ROOT / "examples" / "l_shaped_kitchen.toml"
    assert out.read_bytes() == committed.read_bytes(), "re-run examples/l_shaped_kitchen.py to refresh the spec"


def test_example_is_l_shaped_and_its_switch_is_hidden_behind_the_fridge() -> None:
    from kitchen_sim.core.mdp import Pose
    from kitchen_sim.sim.world import KitchenWorld

    spec = load_spec(ROOT / "examples" / "l_shaped_kitchen.toml")
    xs, ys = {p[0] for p in spec.room.outline}, {p[1] for p in spec.room.outline}
    assert len(spec.room.outline) == 6 and len(xs) == 3 and len(ys) == 3
    world = KitchenWorld(ROOT / "examples" / "l_shaped_kitchen.toml")
    try:
        switch = world.object_ids("LightSwitch")
        lower_leg = [c for c in world.reachable_cells() if c[1] * 0.25 < 3.0]
        seen = [c for c in lower_leg for h in range(4) if set(switch) & {s.object_id for s in
                                                                          world.percept(Pose(*c, h)).visible}]
        assert lower_leg and not seen
    finally:
        world.close()


@pytest.mark.slow
def test_a_short_ddqn_run_on_the_example_kitchen_reaches_success(tmp_path):
    from agent.config import TUNED, TrainConfig
    from agent.train import train

    spec = Path(__file__).resolve().parents[1] / "examples" / "l_shaped_kitchen.toml"
    # Without restart_unsolved: with a 300-episode budget it restarts after 75 episodes without a
    # success, twice here (272 episodes to optimal, against 179 in the first attempt left alone).
    config = TrainConfig(**{**TUNED, "kitchens": (str(spec),), "episodes": 300, "until_optimal": True, "seed": 0,
                            "restart_unsolved": 0.0})
    (row,) = train(config, tmp_path / "run")["kitchens"]
    assert row["success"] and row["fails"] == 0
    assert row["actions"] <= row["optimal_actions"] + 2
