"""``python -m pcs_sym.cli``."""

from . import main

raise SystemExit(main())
