"""`python -m ara_sim` is the `ara-sim` command."""

from ara_sim.cli import main

raise SystemExit(main())
