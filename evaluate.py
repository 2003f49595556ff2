"""``exoped_rl.cli.evaluate``'s command line from a checkout: ``python evaluate.py --help``.

The installed command is the same ``main`` (``exoped-evaluate``); run from the checkout, Python
finds ``exoped_rl`` beside this file.
"""

import sys

from exoped_rl.cli.evaluate import main

if __name__ == "__main__":
    sys.exit(main())
