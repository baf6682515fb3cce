"""``python -m sb3_robust.results`` (``make results``)."""

import sys

from sb3_robust.results.cli import main

sys.exit(main())
