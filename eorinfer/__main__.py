"""``python -m eorinfer`` runs the command-line interface."""

import sys

from eorinfer.cli import main

sys.exit(main())
