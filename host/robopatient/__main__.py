from robopatient.cli import main

raise SystemExit(main())
