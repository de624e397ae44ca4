"""A stand-in node module whose import takes long (as rclpy, numpy and scipy do), for
the start-up signal test: it says when its import has begun, then sleeps in it."""
import sys
import time

print('importing', flush=True)
time.sleep(60.0)


def main() -> None:
    sys.exit(3)   # never reached in the test: the signal comes during the import
