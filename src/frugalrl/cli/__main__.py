from frugalrl.cli.main import main

raise SystemExit(main())
