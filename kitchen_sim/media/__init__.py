"""Pictures of a kitchen: top-down maps, camera frames and videos."""
