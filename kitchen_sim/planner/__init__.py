"""The exact optimal planner that judges policies, and the store of its plans."""
