from transgrasp.cli import main

raise SystemExit(main())
