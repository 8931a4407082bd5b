"""``python -m harness.cosim SPEC -o DIR ...`` (= ``./vtopa cosim``)."""

import sys

from .cli import main

sys.exit(main())
