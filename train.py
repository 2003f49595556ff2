"""``exoped_rl.cli.train``'s command line from a checkout: ``python train.py --help``.

The installed command is the same ``main`` (``exoped-train``); run from the checkout, Python
finds ``exoped_rl`` beside this file.
"""

import sys

from exoped_rl.cli.train import main

if __name__ == "__main__":
    sys.exit(main())
