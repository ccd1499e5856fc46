"""``python -m fingersim.cli``: the ``fingersim`` command."""
import sys

from fingersim.cli import main

sys.exit(main())
