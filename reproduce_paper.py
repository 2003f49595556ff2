"""``exoped_rl.cli.paper`` from a checkout: ``python reproduce_paper.py --help``."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from exoped_rl.cli.paper import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
