"""``exoped_rl.cli.job`` from a checkout: ``python scripts/main_job.py --help``."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from exoped_rl.cli.job import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
