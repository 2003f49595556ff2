"""``exoped_rl.cli.paper``'s command line from a checkout: ``python reproduce_paper.py --help``.

The installed command is the same ``main`` (``exoped-paper``); run from the checkout, Python
finds ``exoped_rl`` beside this file.
"""

import sys

from exoped_rl.cli.paper import main

if __name__ == "__main__":
    sys.exit(main())
