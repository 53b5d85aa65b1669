r"""
Stop every node at a random moment, many times: how many stops end cleanly.

Each round launches the four nodes as ``ros2 launch`` does (``test/session_support.py``) on a
2 s task (so stops from 0.1 s to 5 s fall before, during and after it) and sends each node
SIGINT or SIGTERM at its own random moment. A stop is clean when the node exits 0 and writes
its published counts, and (recorder) leaves a complete bag (summary, footer, metadata.yaml
whose counts match the file). Run:

    AMENT_PREFIX_PATH=.venv ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \\
        .venv/bin/python bench/bench_stop_signals.py [--rounds 100] [--earliest 0.1]

It prints, per node, clean stops / stops, and every unclean one with its log's tail; exit
code 1 if any stop was unclean.
"""

import argparse
from collections import Counter
from pathlib import Path
import sys
import tempfile
import time

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))

from session_support import stop_at_random_moments  # noqa: E402 (after the path)


def main(argv: list[str] | None = None) -> int:
    """Run the rounds and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rounds', type=int, default=100, help='launches (stops per node)')
    parser.add_argument('--earliest', type=float, default=0.1, help='earliest stop, s')
    parser.add_argument('--latest', type=float, default=5.0, help='latest stop, s')
    parser.add_argument('--parallel', type=int, default=2, help='launches at a time')
    parser.add_argument('--seed', type=int, default=20261215)
    args = parser.parse_args(argv)
    started = time.monotonic()
    with tempfile.TemporaryDirectory() as folder:
        results = stop_at_random_moments(Path(folder), args.rounds, seed=args.seed,
                                         earliest_s=args.earliest, latest_s=args.latest,
                                         parallel=args.parallel)
    clean, total = Counter(), Counter()
    unclean = []
    for r in results:
        total[r['executable']] += 1
        ok = r['exit_code'] == 0 and r['counts_written'] and r['bag_complete'] is not False
        clean[r['executable']] += ok
        if not ok:
            unclean.append(r)
    print(f'{args.rounds} launches, stops from {args.earliest} s to {args.latest} s after '
          f'start, SIGINT or SIGTERM at random ({time.monotonic() - started:.0f} s)')
    for name in sorted(total):
        print(f'  {name:<20} {clean[name]:>4} / {total[name]} clean')
    for r in unclean:
        print(f"unclean: {r['executable']} {r['signal']} at {r['delay_s']:.2f} s: exit "
              f"{r['exit_code']}, counts {r['counts_written']}, bag {r['bag_complete']}\n"
              f"{r['log']}")
    return 1 if unclean else 0


if __name__ == '__main__':
    raise SystemExit(main())
