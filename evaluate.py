"""``exoped_rl.cli.evaluate`` from a checkout: ``python evaluate.py --help``."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from exoped_rl.cli.evaluate import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
