"""``exoped_rl.cli.train`` from a checkout: ``python train.py --help``."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from exoped_rl.cli.train import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
