"""A process that writes a bag, flushes after a known message, then waits to be killed.

Usage: python kill_writer.py BAG STORAGE COMPRESSION FLUSHED UNFLUSHED

Writes FLUSHED LoadState messages, calls ``flush()``, prints ``flushed FLUSHED``, writes
UNFLUSHED more (never flushed: the flush interval is a minute), prints ``waiting`` and
sleeps until it is killed. So a kill must leave exactly FLUSHED recoverable messages.
"""
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / 'ros_ws' / 'src' / 'slung_sim'))

from bag_samples import LOAD_STATE, TOPIC, serialized_load_state

from slung_sim.bag.writer import BagWriter, BagWriterOptions


def main() -> None:
    path, storage, compression = sys.argv[1:4]
    flushed, unflushed = int(sys.argv[4]), int(sys.argv[5])
    bag = BagWriter(path, BagWriterOptions(storage=storage, compression=compression,
                                           flush_interval_s=60.0))
    bag.open()
    bag.add_topic(TOPIC, LOAD_STATE)
    for step in range(flushed + unflushed):
        stamp_ns = 10**9 + step * 10**6
        bag.write(TOPIC, stamp_ns, serialized_load_state(step, stamp_ns))
        if step == flushed - 1:
            bag.flush()
            print(f'flushed {flushed}', flush=True)
    print('waiting', flush=True)
    time.sleep(600)


if __name__ == '__main__':
    main()
