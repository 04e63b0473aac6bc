"""``python -m holdfast_sil`` = the ``holdfast-sil`` console entry point."""

from .cli import main

raise SystemExit(main())
