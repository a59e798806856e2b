"""Checks of a kitchen that need its physics or its planner, after the static checks of `kitchen_sim.authoring`."""
