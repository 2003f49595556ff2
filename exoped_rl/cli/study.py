"""``exoped-study``: the learning study's held-out evaluation (``exoped_rl.study``)."""

from exoped_rl.study import main

__all__ = ["main"]
