"""Generated kitchens: deterministic by seed and index, valid, solvable within their band, and refused bad input."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest

from kitchen_sim.checks.validate import validate_file
from kitchen_sim.cli import main
from kitchen_sim.generate.families import FAMILIES
from kitchen_sim.generate.generator import Generated, Options, generate, generate_kitchen
from kitchen_sim.sim.world import KitchenWorld

SINGLE = Options(families=("close", "medium", "far", "out-of-sight"))
"""The one-goal families, whose kitchens are quick to plan."""
SEVERAL = Options(families=("hidden", "two-step"))


@pytest.fixture(scope="module")
def seed_a() -> list[Generated]:
    return list(generate(11, 4, SINGLE))


@pytest.fixture(scope="module")
def seed_b() -> list[Generated]:
    return list(generate(12, 2, SEVERAL))


def _content(kitchen: Generated) -> dict:
    """The spec without what names it, which differs between seeds by construction."""
    data = tomllib.loads(kitchen.text)
    data.pop("name")
    return data


def test_the_same_seed_gives_the_same_bytes_whatever_the_count(seed_a: list[Generated]) -> None:
    again = list(generate(11, 2, SINGLE))
    assert [k.text for k in again] == [k.text for k in seed_a[:2]]
    assert generate_kitchen(11, 3, SINGLE).text == seed_a[3].text


def test_families_are_taken_in_turn(seed_a: list[Generated], seed_b: list[Generated]) -> None:
    assert [k.family for k in seed_a] == list(SINGLE.families)
    assert [k.family for k in seed_b] == list(SEVERAL.families)


def test_every_kitchen_validates_and_solves_within_its_band(tmp_path: Path, seed_a: list[Generated],
                                                            seed_b: list[Generated]) -> None:
    for kitchen in [*seed_a, *seed_b]:
        path = tmp_path / f"{kitchen.name}.toml"
        path.write_text(kitchen.text)
        report = validate_file(path)
        assert report.valid and not report.problems, report.to_text()
        assert report.optimal_actions == kitchen.optimal_actions
        lo, hi = FAMILIES[kitchen.family].band
        assert lo <= kitchen.optimal_actions <= hi, kitchen.to_json()
        assert len(kitchen.task) == {"hidden": 2, "two-step": 2}.get(kitchen.family, 1)


def test_reachable_cells_and_out_of_sight_hold_at_the_start(tmp_path: Path, seed_a: list[Generated]) -> None:
    for kitchen in seed_a:
        path = tmp_path / f"{kitchen.name}.toml"
        path.write_text(kitchen.text)
        world = KitchenWorld(path)
        try:
            assert len(world.reachable_cells()) == kitchen.reachable_cells
            if kitchen.family == "out-of-sight":
                seen = {world.objects[s.object_id].type for s in world.percept().visible}
                assert not seen & {t for _, t in kitchen.task}
        finally:
            world.close()


def test_different_seeds_never_give_the_same_kitchen(seed_a: list[Generated], seed_b: list[Generated]) -> None:
    other = list(generate(13, 2, SINGLE))
    for mine in seed_a[:2]:
        for theirs in other:
            assert _content(mine) != _content(theirs)
    assert {k.name for k in seed_a}.isdisjoint(k.name for k in [*seed_b, *other])


def test_a_narrower_range_is_kept() -> None:
    kitchen = generate_kitchen(11, 0, Options(families=("far",), optimal=(15, 17)))
    assert 15 <= kitchen.optimal_actions <= 17


def test_the_regenerate_hint_in_a_spec_regenerates_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    kitchen = generate_kitchen(11, 0, Options(families=("far",), optimal=(15, 17)))
    hint = next(line for line in kitchen.text.splitlines() if "kitchen-sim scene generate" in line)
    argv = hint.split("kitchen-sim ", 1)[1].split()
    assert main([*argv, "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    assert (tmp_path / f"{kitchen.name}.toml").read_text() == kitchen.text


def test_scene_generate_writes_the_specs_and_lists_them(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                         seed_a: list[Generated]) -> None:
    out = tmp_path / "kitchens"
    argv = ["scene", "generate", "--seed", "11", "--count", "2", "--out", str(out), "--tasks", "close,medium",
            "--json"]
    assert main(argv) == 0
    doc = json.loads(capsys.readouterr().out)
    assert [k["name"] for k in doc["kitchens"]] == ["gen-11-0000", "gen-11-0001"]
    assert [k["family"] for k in doc["kitchens"]] == ["close", "medium"]
    for entry in doc["kitchens"]:
        # Kitchen k depends on its family, not on the other families asked for (its comment's
        # regenerate hint names them, so only the spec itself is compared).
        assert tomllib.loads(Path(entry["spec"]).read_text()) == tomllib.loads(seed_a[entry["index"]].text)
        assert entry["optimal_actions"] > 0 and entry["reachable_cells"] > 0
    assert main(argv) == 2
    assert "exist (pass --overwrite" in capsys.readouterr().err
    assert main(["scene", "show", str(out / "gen-11-0000.toml"), "--out", str(tmp_path / "map.png")]) == 0
    assert (tmp_path / "map.png").stat().st_size > 0


@pytest.mark.parametrize(("extra", "message"), [
    (["--optimal", "1-2"], "--optimal"),
    (["--optimal", "30-40", "--tasks", "close,far"], "close 3-7"),
    (["--optimal", "9-3"], "--optimal"),
    (["--tasks", "close,juggling"], "'juggling'"),
    (["--shapes", "rect,hexagon"], "'hexagon'"),
    (["--count", "0"], "--count"),
])
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                         extra: list[str], message: str) -> None:
    out = tmp_path / "kitchens"
    argv = ["scene", "generate", "--seed", "1", "--out", str(out)] + ([] if "--count" in extra else ["--count", "3"])
    try:
        code = main([*argv, *extra])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    errors = capsys.readouterr().err.strip().splitlines()
    assert len(errors) == 1 and message in errors[0], errors
    assert not out.exists()


@pytest.mark.slow
def test_every_family_of_a_seed_validates_within_its_band(tmp_path: Path) -> None:
    for kitchen in generate(21, len(FAMILIES)):
        path = tmp_path / f"{kitchen.name}.toml"
        path.write_text(kitchen.text)
        report = validate_file(path)
        assert report.valid and not report.problems, report.to_text()
        lo, hi = FAMILIES[kitchen.family].band
        assert report.optimal_actions == kitchen.optimal_actions and lo <= kitchen.optimal_actions <= hi
