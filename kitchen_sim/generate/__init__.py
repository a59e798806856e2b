"""Procedurally generated kitchens: seeded, validated and solvable specs drawn from task families."""
