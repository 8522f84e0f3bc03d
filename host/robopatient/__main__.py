"""`python -m robopatient`: the same as the `robopatient` command."""

from robopatient.cli import main

raise SystemExit(main())
