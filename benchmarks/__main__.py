"""``python -m benchmarks`` is ``annav-bench``."""

from benchmarks.cli import main

raise SystemExit(main())
