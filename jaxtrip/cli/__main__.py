"""``python -m jaxtrip.cli``: the ``jaxtrip`` command."""
from . import main

raise SystemExit(main())
