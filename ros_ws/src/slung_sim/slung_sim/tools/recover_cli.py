"""``slung-bag-recover BAG [BAG ...]``: make bags left by a killed recorder readable.

Each unclosed mcap file is rebuilt from its complete chunks (the original is kept as
``*.killed``), each unclosed sqlite3 file has its open transaction rolled back, and the
bag's ``metadata.yaml`` is rebuilt. A complete bag is left untouched. What was not yet
flushed when the recorder died (at most its ``flush_interval_s``) is lost.
"""
from __future__ import annotations

import sys
from collections.abc import Sequence

from slung_sim.bag.recover import recover_bag
from slung_sim.ros_common.cli import OneLineParser, run_cli


def _main(argv: Sequence[str] | None) -> int:
    parser = OneLineParser(
        prog='slung-bag-recover',
        description='Make a bag left by a killed recorder readable again.')
    parser.add_argument('bags', nargs='+', metavar='BAG',
                        help='bag directory the recorder wrote (or one .mcap file)')
    args = parser.parse_args(argv)
    for bag in args.bags:
        recovered = recover_bag(bag)
        if not recovered:
            print(f'{bag}: complete, nothing to recover')
        for item in recovered:
            print(f'{bag}: recovered {item.message_count} messages from {item.original} '
                  f'into {item.recovered} ({item.discarded_bytes} bytes of torn tail '
                  'discarded)')
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Console script; returns the exit code (0 done, 2 error, one ``error:`` line)."""
    return run_cli(_main, argv)


if __name__ == '__main__':
    sys.exit(main())
