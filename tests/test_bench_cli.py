"""``kitchen-sim bench``: env and learner throughput as one JSON document."""

from __future__ import annotations

import json

from kitchen_sim.cli import main


def test_bench_reports_every_mode_and_the_learner(capsys):
    assert main(["bench", "--steps", "300", "--learner-steps", "200", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["modes"]) == {"uncached", "cached_make", "cached_unwrapped", "repeated_make"}
    for figure in doc["modes"].values():
        assert set(figure["per_kitchen"]) == {"grab-apple", "lights-off", "coffee-on", "open-fridge", "fridge-apple"}
        assert figure["steps_per_s"] > 0
    assert all(0 <= f <= 1 for f in doc["first_visit_fraction"].values())
    physics = doc["physics_per_1000_steps"]
    assert set(physics) == set(doc["first_visit_fraction"])
    assert all(set(p) == {"percept", "collision", "drop"} and min(p.values()) >= 0 for p in physics.values())
    # A 300-step warm-up cannot have seen everything: some timed steps reach PyBullet.
    assert sum(sum(p.values()) for p in physics.values()) > 0
    assert doc["learner"]["steps_per_s"] > 0


def test_bench_rejects_bad_counts(capsys):
    assert main(["bench", "--steps", "0"]) == 2
    assert "--steps" in capsys.readouterr().err
