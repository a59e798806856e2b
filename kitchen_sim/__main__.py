"""Allow ``python -m kitchen_sim``."""

from kitchen_sim.cli import main

raise SystemExit(main())
