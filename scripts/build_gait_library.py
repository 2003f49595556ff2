"""Build the speed-matched 3 x 3 table of the ``speed_matched_library`` baseline (see
exoped_rl/gait_library.py; the ``gait_library`` baseline's table is built by
``python -m exoped_rl.fine_library``).

python scripts/build_gait_library.py [--out policies/data/speed_matched_library.json]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from exoped_rl.gait_library import build, write  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("policies/data/speed_matched_library.json"),
        help="JSON file",
    )
    parser.add_argument(
        "--max-torque-ratio",
        type=float,
        default=1.2,
        help="RMS torque / continuous rating a gait may need (worst joint)",
    )
    args = parser.parse_args(argv)
    library = build(max_torque_ratio=args.max_torque_ratio)
    print(f"written: {write(library, args.out)}")
    for (low, high), row in zip(library["height_bands"], library["gaits"], strict=True):
        for (s_low, s_high), g in zip(library["speed_bands"], row, strict=True):
            print(
                f"  {low}-{high} m, {s_low}-{s_high} m/s: Ls {g['step_length']} Hs "
                f"{g['clearance']} ts {g['step_time']} -> {g['speed']:.3f} m/s, "
                f"torque ratio {g['torque_ratio']:.2f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
