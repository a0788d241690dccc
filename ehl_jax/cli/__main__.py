"""``python -m ehl_jax.cli``: the ``ehl-jax`` command line."""

import sys

from . import main

sys.exit(main())
