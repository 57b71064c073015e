"""``python -m sasc.operators.calibration``."""

from sasc.operators.calibration.cli import main

raise SystemExit(main())
